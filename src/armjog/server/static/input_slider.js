// A spring-loaded vertical slider for mouse, pen and touch (pointer events): dragged up
// or down from its middle it asks for that fraction of the speed along one axis ("z":
// up and down, "pitch": the tool's pitch); letting go recentres it. A spatial arm's
// page has one for z and, with a wrist, one for the pitch, beside the joystick.

const DEADZONE = 0.08;

export class Slider {
  constructor(track, knob, drive, axis) {
    this.track = track;
    this.knob = knob;
    this.drive = drive;
    this.axis = axis;
    this.pointer = null;
    this.value = null;
    track.addEventListener("pointerdown", (event) => this.down(event));
    track.addEventListener("pointermove", (event) => this.move(event));
    for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) {
      track.addEventListener(type, (event) => this.up(event));
    }
    track.addEventListener("contextmenu", (event) => event.preventDefault());
  }

  down(event) {
    if (this.pointer !== null || event.button > 0) return;
    event.preventDefault();
    this.pointer = event.pointerId;
    try {
      this.track.setPointerCapture(event.pointerId);
    } catch {
      // a synthetic or already-gone pointer: track it without capture
    }
    this.track.classList.add("active");
    this.move(event);
    this.drive.update();
  }

  move(event) {
    if (event.pointerId !== this.pointer) return;
    const box = this.track.getBoundingClientRect();
    const half = box.height / 2;
    const d = Math.max(-1, Math.min(1, (box.top + half - event.clientY) / half)); // up is +
    const travel = half - this.knob.offsetHeight / 2;
    this.knob.style.transform = `translateY(${-d * travel}px)`;
    const m = Math.abs(d);
    this.value = m < DEADZONE ? 0 : (Math.sign(d) * (m - DEADZONE)) / (1 - DEADZONE);
  }

  up(event) {
    if (event.pointerId !== this.pointer) return;
    this.reset();
    this.drive.update();
  }

  demand() {
    if (this.value === null) return null;
    return { x: 0, y: 0, [this.axis]: this.value };
  }

  reset() {
    if (this.pointer !== null && this.track.hasPointerCapture(this.pointer)) {
      this.track.releasePointerCapture(this.pointer);
    }
    this.pointer = null;
    this.value = null;
    this.track.classList.remove("active");
    this.knob.style.transform = "";
  }
}
