// A drag joystick for mouse, pen and touch (pointer events). The knob's offset from the
// centre, as a fraction of the pad's radius, is the demand; letting go recentres it.

const DEADZONE = 0.06;

export class Joystick {
  constructor(pad, knob, drive) {
    this.pad = pad;
    this.knob = knob;
    this.drive = drive;
    this.pointer = null;
    this.vector = null;
    pad.addEventListener("pointerdown", (event) => this.down(event));
    pad.addEventListener("pointermove", (event) => this.move(event));
    for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) {
      pad.addEventListener(type, (event) => this.up(event));
    }
    pad.addEventListener("contextmenu", (event) => event.preventDefault());
  }

  down(event) {
    if (this.pointer !== null || event.button > 0) return;
    event.preventDefault();
    this.pointer = event.pointerId;
    try {
      this.pad.setPointerCapture(event.pointerId);
    } catch {
      // a synthetic or already-gone pointer: track it without capture
    }
    this.pad.classList.add("active");
    this.move(event);
    this.drive.update();
  }

  move(event) {
    if (event.pointerId !== this.pointer) return;
    const box = this.pad.getBoundingClientRect();
    const radius = box.width / 2;
    let dx = (event.clientX - (box.left + radius)) / radius;
    let dy = (event.clientY - (box.top + box.height / 2)) / radius;
    const n = Math.hypot(dx, dy);
    if (n > 1) {
      dx /= n;
      dy /= n;
    }
    this.show(dx, dy, radius);
    const m = Math.min(1, n);
    if (m < DEADZONE) this.vector = { x: 0, y: 0 };
    else {
      const k = (m - DEADZONE) / (1 - DEADZONE) / m;
      this.vector = { x: dx * k, y: -dy * k }; // screen down is -y
    }
  }

  up(event) {
    if (event.pointerId !== this.pointer) return;
    this.reset();
    this.drive.update();
  }

  show(dx, dy, radius) {
    const travel = radius - this.knob.offsetWidth / 2;
    this.knob.style.transform = `translate(${dx * travel}px, ${dy * travel}px)`;
  }

  demand() {
    return this.vector;
  }

  reset() {
    if (this.pointer !== null && this.pad.hasPointerCapture(this.pointer)) {
      this.pad.releasePointerCapture(this.pointer);
    }
    this.pointer = null;
    this.vector = null;
    this.pad.classList.remove("active");
    this.knob.style.transform = "";
  }
}
