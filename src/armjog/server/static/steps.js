// Step jog: with a step size chosen (1, 5 or 10 mm), each press of a direction (a key,
// or a button of the step pad) moves the tip that far, exactly: a planned straight move
// to the point that far from where the tip rests (POST /api/target/go), like a
// click-to-go target, so the arm comes to rest there. On a spatial arm the up and down
// keys step z the same, and the pitch keys turn the tool's pitch by as many degrees
// (1, 5 or 10°) with the tool point held. Presses that come while a step is under way
// add up, and go as one step when it has arrived.

export const STEP_SIZES_M = [0.001, 0.005, 0.01];

/** Degrees of pitch per metre of step size: a 1 mm step turns the pitch 1°. */
export const PITCH_DEG_PER_STEP_M = 1000;

export class StepJog {
  constructor(api, { tip, speed, canStart, toast, describe, toBase = (dx, dy) => [dx, dy], pitch = () => null }) {
    this.api = api;
    this.tip = tip; // () => {x, y[, z]} of the latest state, m
    this.pitch = pitch; // () => the tool's pitch now, deg, or null (no wrist)
    this.toBase = toBase; // (dx, dy) of the keys => (x, y) in the base frame, m
    this.speed = speed; // () => cruise speed, m/s
    this.canStart = canStart; // () => "" if this page may start a move now, else why not
    this.toast = toast;
    this.describe = describe; // (answer) => why a refused step was refused, in words
    this.size = 0; // m; 0: the keys and the pad jog while held
    this.pending = none(); // presses not sent yet: x, y, z in m, pitch in deg
    this.moveId = null; // the step under way
    this.sending = false;
  }

  get active() {
    return this.size > 0;
  }

  /** One press toward (dx, dy) (a unit direction), or up (dz = ±1), or turning the
   * pitch (dpitch = ±1). */
  press(dx, dy, dz = 0, dpitch = 0) {
    if (!this.active) return;
    this.pending.x += dx * this.size;
    this.pending.y += dy * this.size;
    this.pending.z += dz * this.size;
    this.pending.pitch += dpitch * this.size * PITCH_DEG_PER_STEP_M;
    if (!this.sending && this.moveId === null) this.send();
  }

  async send() {
    const { x: dx, y: dy, z: dz, pitch: dpitch } = this.pending;
    this.pending = none();
    if (dx === 0 && dy === 0 && dz === 0 && dpitch === 0) return null;
    const why = this.canStart();
    const tip = this.tip();
    const pitch = dpitch === 0 ? null : this.pitch();
    if (why || tip === null || (dpitch !== 0 && pitch === null)) {
      this.toast(`Step not taken: ${why || "no position from the arm yet"}`, "error");
      return null;
    }
    this.sending = true;
    const [bx, by] = this.toBase(dx, dy);
    const target = { x: tip.x + bx, y: tip.y + by };
    if (tip.z !== undefined) target.z = tip.z + dz; // a spatial arm's; else it keeps the height
    if (pitch !== null) target.pitch_deg = pitch + dpitch; // else the pitch is held
    const answer = await this.api.post("/api/target/go", { ...target, speed_mps: this.speed() }, { driver: true });
    this.sending = false;
    if (answer.ok) this.moveId = answer.move.id;
    else {
      this.pending = none();
      this.toast(`Step not taken: ${this.describe(answer)}`, "error");
    }
    return answer;
  }

  /** A move ended: if it was the step under way, send the presses that came meanwhile
   * (only if it arrived; a cancelled step forgets them). */
  moveEnded(move) {
    if (move.id !== this.moveId) return;
    this.moveId = null;
    if (move.state === "finished") this.send();
    else this.pending = none();
  }

  /** STOP: forget the presses not yet sent. */
  reset() {
    this.pending = none();
  }
}

/** No step. */
function none() {
  return { x: 0, y: 0, z: 0, pitch: 0 };
}
