// The joint-jog panel: for every joint of the arm a − and a + button (press and hold:
// the joint turns that way) and a slider over its range (press, drag and hold: the
// joint turns toward the slider's angle, slowing down as it gets there). They are
// inputs of the Drive, like the keys: the page sends {"type": "joint_jog", joint,
// rate} while one is held and stop when it is let go, so a joint jog has the tip jog's
// dead-man behaviour and goes through the same loop and limits. When nothing is held
// the sliders show where the joints are.

import { jointName } from "./words.js";

const DEG = 180 / Math.PI;

/** A slider's joint slows down within this time of its angle, s. */
export const SLOW_TIME_S = 0.3;

/** Nearer than this to a slider's angle, the joint is there: rate zero (held), rad. */
export const ARRIVED_RAD = 0.05 / DEG;

export class JointPanel {
  constructor(container, arm, drive) {
    this.arm = arm;
    this.drive = drive;
    this.held = null; // {joint, sign} for a button, {joint, goal} (rad) for a slider
    this.angles = {}; // rad, from the latest state
    this.rows = {};
    for (const [name, j] of Object.entries(arm.joints)) {
      const row = document.createElement("div");
      row.className = "joint-row";
      row.dataset.joint = name;
      const label = document.createElement("span");
      label.className = "joint-name";
      label.textContent = jointName(name);
      const minus = this.button(name, -1, `turn ${name} down (hold)`, "−");
      const slider = document.createElement("input");
      slider.type = "range";
      slider.min = String(j.min_deg);
      slider.max = String(j.max_deg);
      slider.step = "0.1";
      slider.id = `joint-${name}`;
      slider.setAttribute("aria-label", `${name}: hold and drag to turn the joint to an angle`);
      const plus = this.button(name, 1, `turn ${name} up (hold)`, "+");
      const value = document.createElement("output");
      value.className = "joint-value";
      value.textContent = "—";
      row.append(label, minus, slider, plus, value);
      container.append(row);
      this.rows[name] = { slider, value };
      slider.addEventListener("pointerdown", (event) => {
        if (event.button > 0) return;
        this.held = { joint: name, goal: Number(slider.value) / DEG, pointer: event.pointerId };
        this.drive.update();
      });
      slider.addEventListener("input", () => {
        if (this.held && this.held.joint === name && "goal" in this.held) {
          this.held.goal = Number(slider.value) / DEG;
          this.drive.update();
        }
      });
    }
    for (const type of ["pointerup", "pointercancel"]) {
      window.addEventListener(type, () => this.release(), { capture: true });
    }
    window.addEventListener("blur", () => this.release());
  }

  button(name, sign, title, text) {
    const b = document.createElement("button");
    b.type = "button";
    b.className = "btn btn-joint";
    b.dataset.joint = name;
    b.dataset.sign = String(sign);
    b.title = title;
    b.setAttribute("aria-label", title);
    b.textContent = text;
    b.addEventListener("pointerdown", (event) => {
      if (event.button > 0) return;
      event.preventDefault();
      this.held = { joint: name, sign };
      this.drive.update();
    });
    b.addEventListener("contextmenu", (event) => event.preventDefault());
    return b;
  }

  release() {
    if (this.held === null) return;
    this.held = null;
    this.drive.update();
    this.show();
  }

  /** The joint's jog rate at the set speed: its max_rate_dps times the speed's share of
   * the arm's top tip speed (and the fine factor), rad/s. */
  rate(joint) {
    const share = this.drive.effectiveSpeed() / this.drive.maxSpeed;
    return (this.arm.joints[joint].max_rate_dps / DEG) * Math.max(0, Math.min(1, share));
  }

  jointDemand() {
    const h = this.held;
    if (h === null) return null;
    const top = this.rate(h.joint);
    if ("sign" in h) return { joint: h.joint, rate: h.sign * top };
    const now = this.angles[h.joint];
    if (now === undefined) return { joint: h.joint, rate: 0 };
    const error = h.goal - now;
    if (Math.abs(error) < ARRIVED_RAD) return { joint: h.joint, rate: 0 };
    const rate = Math.max(-top, Math.min(top, error / SLOW_TIME_S));
    return { joint: h.joint, rate };
  }

  demand() {
    return null;
  }

  reset() {
    this.held = null;
    this.show();
  }

  /** The joints from a state message (rad). */
  update(joints) {
    this.angles = joints || {};
    this.show();
  }

  show() {
    for (const [name, { slider, value }] of Object.entries(this.rows)) {
      const angle = this.angles[name];
      if (angle === undefined) continue;
      const text = `${(angle * DEG).toFixed(1)}°`;
      if (value.textContent !== text) value.textContent = text;
      const holding = this.held !== null && this.held.joint === name && "goal" in this.held;
      if (!holding) slider.value = String(angle * DEG);
    }
  }
}
