// Arrow keys and WASD move the tip; Shift for fine moves; Space or Escape = STOP;
// [ and ] change the speed. Keys are read by position (event.code), so WASD works on
// any layout. Focus loss forgets held keys: their keyup may never come.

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

export class Keyboard {
  constructor(drive, { onStop, onSpeedStep }) {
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
  }

  keydown(event) {
    if (event.ctrlKey || event.metaKey || event.altKey) return;
    const code = event.code;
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
