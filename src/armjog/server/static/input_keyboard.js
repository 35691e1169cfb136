// Arrow keys and WASD move the tip (while held, or one step a press when a step size is
// chosen); Shift for fine moves; Space or Escape = STOP; [ and ] change the speed; M
// marks a keyframe, G switches the workspace between "Hold to jog" and "Click to go",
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
    const { stepping = () => false, onStep = () => {}, onHome = () => {}, onGripper = () => {} } = options;
    this.stepping = stepping; // () => true when a press is one step
    this.onStep = onStep; // (dx, dy)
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
    if (code === "KeyM" || code === "KeyG" || code === "Enter" || code === "NumpadEnter") {
      if (code !== "KeyM" && code !== "KeyG" && event.target instanceof HTMLButtonElement) return;
      event.preventDefault();
      if (event.repeat) return;
      if (code === "KeyM") this.onMark();
      else if (code === "KeyG") this.onToggleMode();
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
    for (const code of this.held) {
      x += DIRECTIONS[code][0];
      y += DIRECTIONS[code][1];
    }
    const n = Math.hypot(x, y);
    return n > 0 ? { x: x / n, y: y / n } : { x: 0, y: 0 };
  }

  reset() {
    this.held.clear();
  }
}
