// Arrow keys and WASD move the tip (while held, or one step a press when a step size is
// chosen); on a spatial arm E or PageUp move it up and Q or PageDown down, R and F
// turn the tool's pitch up and down (while held, or a step a press as the arrows), and T switches the jog frame between
// the base's x, y, z and the cylinder's out, round, up; Shift for fine moves; Space or Escape = STOP; [ and ] change the speed; M
// marks a keyframe, G switches the workspace between "Hold to jog" and "Click to go", V
// between the flat drawing and the 3D view,
// Enter goes to the previewed target, H previews the move Home, O and C open and close
// the gripper. Keys are read by
// position (event.code), so WASD works on any layout. Focus loss forgets held keys:
// their keyup may never come. While typing in a text field (the program editor) only
// Escape is taken: it still stops the arm.

const DIRECTIONS = {
  ArrowUp: [0, 1],
  KeyW: [0, 1],
  ArrowDown: [0, -1],
  KeyS: [0, -1],
  ArrowLeft: [-1, 0],
  KeyA: [-1, 0],
  ArrowRight: [1, 0],
  KeyD: [1, 0],
};

/** A spatial arm's third axis and its tool's pitch: held keys, [z, pitch]. */
const UP_DOWN = {
  KeyE: [1, 0],
  PageUp: [1, 0],
  KeyQ: [-1, 0],
  PageDown: [-1, 0],
  KeyR: [0, 1],
  KeyF: [0, -1],
};

/** True for elements that take typing: the keys belong to them, not to the arm. */
export function isEditable(el) {
  if (!el || !(el instanceof Element)) return false;
  if (el.isContentEditable) return true;
  const tag = el.tagName;
  if (tag === "TEXTAREA" || tag === "SELECT") return true;
  if (tag !== "INPUT") return false;
  return !["range", "button", "checkbox", "radio", "submit", "reset", "file", "color"].includes(el.type);
}

export class Keyboard {
  constructor(drive, options) {
    const { onStop, onSpeedStep, onMark = () => {}, onToggleMode = () => {}, onGo = () => {} } = options;
    const { onToggleView = () => {}, onToggleFrame = () => {}, axes = () => ({ z: false, pitch: false }) } = options;
    this.onToggleView = onToggleView;
    this.onToggleFrame = onToggleFrame;
    this.axes = axes; // () => {z, pitch}: which of the extra keys this arm takes
    const { stepping = () => false, onStep = () => {}, onHome = () => {}, onGripper = () => {} } = options;
    this.stepping = stepping; // () => true when a press is one step
    this.onStep = onStep; // (dx, dy, dz, dpitch)
    this.onHome = onHome;
    this.onGripper = onGripper; // ("open" | "close")
    this.drive = drive;
    this.held = new Set();
    window.addEventListener("keydown", (event) => this.keydown(event), { capture: true });
    window.addEventListener("keyup", (event) => this.keyup(event), { capture: true });
    window.addEventListener("blur", () => {
      this.drive.fineKey = false;
      this.reset();
      this.drive.update();
    });
    this.onStop = onStop;
    this.onSpeedStep = onSpeedStep;
    this.onMark = onMark;
    this.onToggleMode = onToggleMode;
    this.onGo = onGo;
  }

  keydown(event) {
    if (event.ctrlKey || event.metaKey || event.altKey) return;
    const code = event.code;
    if (isEditable(event.target) && code !== "Escape") return;
    if (code === "KeyH" || code === "KeyO" || code === "KeyC") {
      event.preventDefault();
      if (event.repeat) return;
      if (code === "KeyH") this.onHome();
      else this.onGripper(code === "KeyO" ? "open" : "close");
      return;
    }
    if (code in UP_DOWN) {
      const [dz, dp] = UP_DOWN[code];
      const axes = this.axes();
      if ((dz && !axes.z) || (dp && !axes.pitch)) return; // not this arm's: the key is free
      event.preventDefault();
      this.drive.fineKey = event.shiftKey;
      if (this.stepping()) {
        if (!event.repeat) this.onStep(0, 0, dz, dp);
        return;
      }
      if (!this.held.has(code)) {
        this.held.add(code);
        this.drive.update();
      }
      return;
    }
    if (code === "KeyT") {
      if (!this.axes().z) return;
      event.preventDefault();
      if (!event.repeat) this.onToggleFrame();
      return;
    }
    if (code === "KeyM" || code === "KeyG" || code === "KeyV" || code === "Enter" || code === "NumpadEnter") {
      if (code.startsWith("Enter") || code === "NumpadEnter") {
        if (event.target instanceof HTMLButtonElement) return;
      }
      event.preventDefault();
      if (event.repeat) return;
      if (code === "KeyM") this.onMark();
      else if (code === "KeyG") this.onToggleMode();
      else if (code === "KeyV") this.onToggleView();
      else this.onGo();
      return;
    }
    if (code === "Space" || code === "Escape") {
      event.preventDefault();
      if (!event.repeat) this.onStop();
      return;
    }
    if (code === "ShiftLeft" || code === "ShiftRight") {
      this.drive.fineKey = true;
      return;
    }
    if (code === "BracketLeft" || code === "BracketRight") {
      event.preventDefault();
      this.onSpeedStep(code === "BracketRight" ? 1 : -1);
      return;
    }
    if (code in DIRECTIONS) {
      event.preventDefault(); // no scrolling, and the slider does not take the arrows
      this.drive.fineKey = event.shiftKey;
      if (this.stepping()) {
        if (!event.repeat) this.onStep(...DIRECTIONS[code]);
        return;
      }
      if (!this.held.has(code)) {
        this.held.add(code);
        this.drive.update();
      }
    }
  }

  keyup(event) {
    const code = event.code;
    if (code === "ShiftLeft" || code === "ShiftRight") {
      this.drive.fineKey = false;
      return;
    }
    if (this.held.delete(code)) {
      event.preventDefault();
      this.drive.update();
    }
  }

  demand() {
    if (this.held.size === 0) return null;
    let x = 0;
    let y = 0;
    let z = 0;
    let pitch = 0;
    for (const code of this.held) {
      if (code in DIRECTIONS) {
        x += DIRECTIONS[code][0];
        y += DIRECTIONS[code][1];
      } else {
        z += UP_DOWN[code][0];
        pitch += UP_DOWN[code][1];
      }
    }
    const n = Math.hypot(x, y, z);
    const k = n > 0 ? 1 / n : 0;
    return { x: x * k, y: y * k, z: z * k, pitch: Math.sign(pitch) };
  }

  reset() {
    this.held.clear();
  }
}
