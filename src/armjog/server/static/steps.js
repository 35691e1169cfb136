// Step jog: with a step size chosen (1, 5 or 10 mm), each press of a direction (a key,
// or a button of the step pad) moves the tip that far, exactly: a planned straight move
// to the point that far from where the tip rests (POST /api/target/go), like a
// click-to-go target, so the arm comes to rest there. Presses that come while a step is
// under way add up, and go as one step when it has arrived.

export const STEP_SIZES_M = [0.001, 0.005, 0.01];

export class StepJog {
  constructor(api, { tip, speed, canStart, toast, describe, toBase = (dx, dy) => [dx, dy] }) {
    this.api = api;
    this.tip = tip; // () => {x, y[, z]} of the latest state, m
    this.toBase = toBase; // (dx, dy) of the keys => (x, y) in the base frame, m
    this.speed = speed; // () => cruise speed, m/s
    this.canStart = canStart; // () => "" if this page may start a move now, else why not
    this.toast = toast;
    this.describe = describe; // (answer) => why a refused step was refused, in words
    this.size = 0; // m; 0: the keys and the pad jog while held
    this.pending = { x: 0, y: 0 }; // m, presses not sent yet
    this.moveId = null; // the step under way
    this.sending = false;
  }

  get active() {
    return this.size > 0;
  }

  /** One press toward (dx, dy) (a unit direction). */
  press(dx, dy) {
    if (!this.active) return;
    this.pending.x += dx * this.size;
    this.pending.y += dy * this.size;
    if (!this.sending && this.moveId === null) this.send();
  }

  async send() {
    const { x: dx, y: dy } = this.pending;
    this.pending = { x: 0, y: 0 };
    if (dx === 0 && dy === 0) return null;
    const why = this.canStart();
    const tip = this.tip();
    if (why || tip === null) {
      this.toast(`Step not taken: ${why || "no position from the arm yet"}`, "error");
      return null;
    }
    this.sending = true;
    const [bx, by] = this.toBase(dx, dy);
    const target = { x: tip.x + bx, y: tip.y + by };
    if (tip.z !== undefined) target.z = tip.z; // a spatial arm's step keeps the height
    const answer = await this.api.post("/api/target/go", { ...target, speed_mps: this.speed() }, { driver: true });
    this.sending = false;
    if (answer.ok) this.moveId = answer.move.id;
    else {
      this.pending = { x: 0, y: 0 };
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
    else this.pending = { x: 0, y: 0 };
  }

  /** STOP: forget the presses not yet sent. */
  reset() {
    this.pending = { x: 0, y: 0 };
  }
}
