// Turns the inputs into jog messages, with dead-man behaviour.
//
// Each input has `demand()`: null when it is not held, else a vector {x, y[, z, pitch]}
// of length at most 1 (a fraction of the speed; x right and y up as on the screen, z
// up, pitch up), and `reset()` to forget what is held. On a planar arm x and y are the
// arm's; on a spatial arm y is forward and x to the right, in the base frame (x
// forward, y left) or, with the cylindrical frame chosen, out from the base and round
// it (counter-clockwise seen from above is left), and z and pitch are sent as vz and
// pitch_dps. An input
// may instead have `jointDemand()`: null, or {joint, rate} (rad/s) for one joint (the
// joint-jog panel); while one is held, tip inputs are ignored. While any input is held,
// this sends {"type": "jog"} (or "joint_jog") at least SEND_HZ times a second and at
// least ten times per jog_timeout_s (the server stops the arm when jogs go stale); when
// the last one is released it sends {"type": "stop"}. STOP latches: inputs are ignored
// until every one of them has been released, so a held key or a deflected stick does
// not restart the arm.

export const SEND_HZ = 40;

/** Resends per jog timeout, at least: a held input never comes near it. */
export const RESENDS_PER_TIMEOUT = 10;

/** Fraction of the speed for fine moves (Shift, or the Fine button). */
export const FINE = 0.2;

/** The pitch rate at full deflection, as a fraction of the wrist joint's rate limit. */
export const PITCH_FRACTION = 0.5;

export class Drive {
  constructor(connection, { maxSpeed, jogTimeoutS = 0.1, spatial = false, pitchDps = 0, tip = () => null }) {
    this.connection = connection;
    this.maxSpeed = maxSpeed;
    this.spatial = spatial; // the arm takes vz (and pitch_dps where pitchDps > 0)
    this.pitchDps = pitchDps; // deg/s at full deflection, 0: no pitch
    this.tip = tip; // () => {x, y} m, the tip now, for the cylindrical frame
    this.frame = "base"; // or "cylindrical"
    this.speed = Math.min(0.1, maxSpeed);
    this.fineToggle = false;
    this.fineKey = false;
    this.inputs = [];
    this.enabled = false; // the socket is open and this client drives
    this.latched = false;
    this.moving = false; // the last message sent was a jog
    this.command = { vx: 0, vy: 0 };
    this.listeners = new Set();
    /** Between resends while an input is held, ms. */
    this.periodMs = Math.min(1000 / SEND_HZ, (1000 * jogTimeoutS) / RESENDS_PER_TIMEOUT);
    setInterval(() => this.update(), this.periodMs);
  }

  add(input) {
    this.inputs.push(input);
    return input;
  }

  get fine() {
    return this.fineToggle || this.fineKey;
  }

  /** The tip velocity the inputs ask for ({vx, vy[, vz, pitch_dps]}, m/s and deg/s),
   * or null when nothing is held. */
  wanted() {
    let x = 0;
    let y = 0;
    let z = 0;
    let pitch = 0;
    let held = false;
    for (const input of this.inputs) {
      const d = input.demand();
      if (d === null) continue;
      held = true;
      x += d.x || 0;
      y += d.y || 0;
      z += d.z || 0;
      pitch += d.pitch || 0;
    }
    if (!held) return null;
    if (!this.spatial) z = 0;
    const n = Math.hypot(x, y, z);
    if (n > 1) {
      x /= n;
      y /= n;
      z /= n;
    }
    pitch = Math.max(-1, Math.min(1, pitch));
    const speed = this.effectiveSpeed();
    if (!this.spatial) return { vx: x * speed, vy: y * speed };
    const [vx, vy] = this.toBase(y, -x);
    const pitchDps = this.pitchDps * (this.fine ? FINE : 1) * pitch;
    return { vx: vx * speed, vy: vy * speed, vz: z * speed, pitch_dps: pitchDps };
  }

  /** (forward, left) in the chosen frame as (x, y) in the base frame. */
  toBase(forward, left) {
    if (this.frame !== "cylindrical") return [forward, left];
    const tip = this.tip();
    const r = tip ? Math.hypot(tip.x, tip.y) : 0;
    if (!(r > 1e-6)) return [forward, left]; // on the base's axis: as the base frame
    const [cx, cy] = [tip.x / r, tip.y / r]; // out from the base
    return [forward * cx - left * cy, forward * cy + left * cx];
  }

  /** The speed an input at full deflection asks for, m/s. */
  effectiveSpeed() {
    return this.speed * (this.fine ? FINE : 1);
  }

  /** The joint jog an input asks for, {joint, rate}, or null. */
  jointWanted() {
    for (const input of this.inputs) {
      const d = input.jointDemand ? input.jointDemand() : null;
      if (d !== null) return d;
    }
    return null;
  }

  /** Send what the inputs want now; called every periodMs and on every change. */
  update() {
    const joint = this.enabled ? this.jointWanted() : null;
    const wanted = this.enabled && joint === null ? this.wanted() : null;
    if (this.latched && wanted === null && joint === null) this.latched = false;
    if (joint !== null && !this.latched) {
      this.command = { vx: 0, vy: 0 };
      this.moving = this.connection.send({ type: "joint_jog", joint: joint.joint, rate: joint.rate });
    } else if (wanted !== null && !this.latched) {
      this.command = wanted;
      this.moving = this.connection.send({ type: "jog", ...wanted });
    } else if (this.moving) {
      this.command = { vx: 0, vy: 0 };
      this.connection.send({ type: "stop" });
      this.moving = false;
    }
    for (const listener of this.listeners) listener(this);
  }

  /** STOP: send stop now, forget held inputs, and ignore them until all are released. */
  stop() {
    this.connection.send({ type: "stop" });
    this.moving = false;
    this.latched = true;
    this.command = { vx: 0, vy: 0 };
    for (const input of this.inputs) input.reset();
    this.update();
  }

  /** Forget every held input (hidden page, lost focus, lost the driver's seat). */
  releaseAll() {
    for (const input of this.inputs) input.reset();
    this.update();
  }

  setEnabled(enabled) {
    if (enabled === this.enabled) return;
    this.enabled = enabled;
    if (!enabled) this.releaseAll();
    else this.latched = true; // start from rest: whatever is held now must be let go
    this.update();
  }

  setSpeed(speed) {
    this.speed = Math.max(0, Math.min(this.maxSpeed, speed));
  }
}
