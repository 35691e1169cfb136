// Gamepads through the browser's Gamepad API, in its standard layout and the Interbotix
// one: the left stick is the tip in the horizontal plane, with a radial deadzone; on a
// spatial arm the triggers move it up (RT) and down (LT) and the right stick turns the
// tool's pitch; B is STOP, Start previews the move home (and goes, pressed again once
// it is planned), A closes the gripper and X opens it, the D-pad's up and down step the
// speed. Browsers expose gamepads only to secure contexts (https, or http on
// localhost) and only after a button press on the page.

export const DEADZONE = 0.15;
/** A trigger's value below this counts as released. */
export const TRIGGER_DEADZONE = 0.1;
const STOP_BUTTON = 1;
/** Standard mapping: buttons[i] and what a press does (edge-triggered). */
const PRESSES = { 0: "close", 2: "open", 9: "home", 12: "faster", 13: "slower" };
const RT = 7;
const LT = 6;
const RIGHT_Y = 3;

/** Radial deadzone: |s| < DEADZONE is centred; beyond, rescaled so the edge is 1. */
export function applyDeadzone(x, y, deadzone = DEADZONE) {
  const n = Math.hypot(x, y);
  if (n < deadzone) return null;
  const m = Math.min(1, (n - deadzone) / (1 - deadzone));
  return { x: (x / n) * m, y: (y / n) * m };
}

export class Gamepads {
  constructor(drive, { onStop, onChange, onPress = () => {}, axes = () => ({ z: false, pitch: false }) }) {
    this.drive = drive;
    this.onStop = onStop;
    this.onChange = onChange;
    this.onPress = onPress; // ("home" | "open" | "close" | "faster" | "slower")
    this.axes = axes; // () => {z, pitch}: which of the extra axes this arm takes
    this.wasDown = new Set();
    this.stopWasDown = false;
    this.name = null;
    this.supported = typeof navigator.getGamepads === "function";
    window.addEventListener("gamepadconnected", () => this.refresh());
    window.addEventListener("gamepaddisconnected", () => {
      this.refresh();
      this.drive.update();
    });
  }

  pad() {
    if (!this.supported) return null;
    let pads;
    try {
      pads = navigator.getGamepads();
    } catch {
      return null; // not allowed here (an insecure context)
    }
    for (const pad of pads) if (pad && pad.connected) return pad;
    return null;
  }

  refresh() {
    const pad = this.pad();
    const name = pad ? pad.id : null;
    if (name !== this.name) {
      this.name = name;
      this.onChange(name);
    }
  }

  demand() {
    const pad = this.pad();
    if (pad === null) return null;
    const stop = pad.buttons[STOP_BUTTON] && pad.buttons[STOP_BUTTON].pressed;
    if (stop && !this.stopWasDown) queueMicrotask(() => this.onStop());
    this.stopWasDown = Boolean(stop);
    for (const [index, action] of Object.entries(PRESSES)) {
      const b = pad.buttons[index];
      const down = Boolean(b && b.pressed);
      if (down && !this.wasDown.has(index)) queueMicrotask(() => this.onPress(action));
      if (down) this.wasDown.add(index);
      else this.wasDown.delete(index);
    }
    const axes = this.axes();
    const v = applyDeadzone(pad.axes[0] || 0, pad.axes[1] || 0);
    const value = (i) => (pad.buttons[i] && pad.buttons[i].value > TRIGGER_DEADZONE ? pad.buttons[i].value : 0);
    const z = axes.z ? value(RT) - value(LT) : 0;
    const p = axes.pitch ? -(pad.axes[RIGHT_Y] || 0) : 0; // stick up is axis -1
    const pitch = Math.abs(p) < DEADZONE ? 0 : Math.sign(p) * (Math.abs(p) - DEADZONE) / (1 - DEADZONE);
    if (v === null && z === 0 && pitch === 0) return null;
    return { x: v ? v.x : 0, y: v ? -v.y : 0, z, pitch }; // stick up is axis -1
  }

  reset() {}
}
