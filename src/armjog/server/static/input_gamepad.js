// Gamepads through the browser's Gamepad API: the left stick is the tip velocity, with a
// radial deadzone; B (button 1) is STOP. Browsers expose gamepads only to secure
// contexts (https, or http on localhost) and only after a button press on the page.

export const DEADZONE = 0.15;
const STOP_BUTTON = 1;

/** Radial deadzone: |s| < DEADZONE is centred; beyond, rescaled so the edge is 1. */
export function applyDeadzone(x, y, deadzone = DEADZONE) {
  const n = Math.hypot(x, y);
  if (n < deadzone) return null;
  const m = Math.min(1, (n - deadzone) / (1 - deadzone));
  return { x: (x / n) * m, y: (y / n) * m };
}

export class Gamepads {
  constructor(drive, { onStop, onChange }) {
    this.drive = drive;
    this.onStop = onStop;
    this.onChange = onChange;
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
    const v = applyDeadzone(pad.axes[0] || 0, pad.axes[1] || 0);
    return v === null ? null : { x: v.x, y: -v.y }; // stick up is axis -1
  }

  reset() {}
}
