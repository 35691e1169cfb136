// The readouts, the status and limit chips, the fault banner and the session pills.

import { limitsText } from "./words.js";

export { limitText } from "./words.js";

const DEG = 180 / Math.PI;

export const STATUS_TEXT = {
  ok: "moving as commanded",
  scaled: "slowed to a speed limit",
  near_singular: "near a singularity: damped",
  at_limit: "at a limit: sliding along it",
  stopped: "stopped",
  timeout: "no input: stopped by the watchdog",
  rejected: "bad message: stopped",
  fault: "backend fault: stopped",
};

/** Set an element's text only when it changes (no needless layout and paint). */
function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

function fmt(value, digits = 1) {
  if (value === null || value === undefined || !Number.isFinite(value)) return "—";
  const text = value.toFixed(digits);
  return text === `-${(0).toFixed(digits)}` ? (0).toFixed(digits) : text;
}

export class Panel {
  constructor(arm, { tabName = "" } = {}) {
    this.arm = arm;
    this.tabName = tabName; // this tab's name, as the others see it in its label
    this.el = Object.fromEntries(
      [
        "alpha", "beta", "alpha-rate", "beta-rate", "tip-x", "tip-y", "tip-speed", "scale",
        "manip", "manip-fill", "manip-band", "status", "status-text", "limit", "fault",
        "loop-info", "extra-joints", "conn", "role", "take-over", "viewing", "viewing-text",
        "offline", "tip-z", "yaw", "pitch",
      ].map((id) => [id, document.getElementById(id)]),
    );
    this.el["manip-band"].style.width = `${100 * arm.singular_band}%`;
    this.extraShown = "";
    this.sessionShown = "";
  }

  update(t) {
    const e = this.el;
    setText(e.alpha, fmt(t.alpha * DEG));
    setText(e.beta, fmt(t.beta * DEG));
    setText(e["alpha-rate"], fmt(t.alpha_rate * DEG));
    setText(e["beta-rate"], fmt(t.beta_rate * DEG));
    setText(e["tip-x"], fmt(t.x * 1000));
    setText(e["tip-y"], fmt(t.y * 1000));
    if (t.z !== undefined) {
      setText(e["tip-z"], fmt(t.z * 1000));
      setText(e.yaw, fmt(t.yaw * DEG));
      if (t.pitch !== undefined) setText(e.pitch, fmt(t.pitch * DEG));
    }
    setText(e["tip-speed"], fmt(this.tipSpeed(t) * 1000, 0));
    setText(e.scale, fmt(t.scale, 2));
    setText(e.manip, fmt(t.manipulability, 3));
    const fill = `${(Math.max(0, Math.min(1, t.manipulability)) * 100).toFixed(1)}%`;
    if (e["manip-fill"].style.width !== fill) e["manip-fill"].style.width = fill;

    if (e.status.dataset.status !== t.status) {
      e.status.dataset.status = t.status;
      document.body.dataset.status = t.status;
    }
    setText(e["status-text"], STATUS_TEXT[t.status] || t.status);
    const limit = limitsText(t, this.arm);
    if (e.limit.hidden !== !limit) e.limit.hidden = !limit;
    setText(e.limit, limit ? `limit: ${limit}` : "");

    if (e.fault.hidden !== !t.fault) e.fault.hidden = !t.fault;
    if (t.fault) {
      setText(e.fault, `Backend fault: ${t.fault}. Motion is stopped; reconnecting to the arm…`);
    }
    const late = t.late_ticks ? ` · ${t.late_ticks} late ticks` : "";
    const rejected = t.rejected ? ` · ${t.rejected} rejected` : "";
    setText(e["loop-info"], `loop ${fmt(this.arm.rate_hz, 0)} Hz · ${t.mode}${rejected}${late}`);
    this.updateExtraJoints(t.joints || {});
  }

  /** |v| of the tip: a planar arm's from the joint rates, v = J(α, β) · (α̇, β̇); a
   * spatial arm's from its last two positions (m/s). */
  tipSpeed(t) {
    if (t.z !== undefined) {
      const before = this.lastTip;
      this.lastTip = t;
      if (!before || !(t.t > before.t)) return before ? this.lastSpeed || 0 : 0;
      const d = Math.hypot(t.x - before.x, t.y - before.y, t.z - before.z);
      this.lastSpeed = d / (t.t - before.t);
      return this.lastSpeed;
    }
    const { l1, l2 } = this.arm;
    const bAbs = this.arm.elbow === "absolute" ? t.beta : t.alpha + t.beta;
    const bRate = this.arm.elbow === "absolute" ? t.beta_rate : t.alpha_rate + t.beta_rate;
    const vx = -l1 * Math.sin(t.alpha) * t.alpha_rate - l2 * Math.sin(bAbs) * bRate;
    const vy = l1 * Math.cos(t.alpha) * t.alpha_rate + l2 * Math.cos(bAbs) * bRate;
    return Math.hypot(vx, vy);
  }

  updateExtraJoints(joints) {
    const names = Object.keys(joints).filter((n) => n !== "alpha" && n !== "beta");
    const el = this.el["extra-joints"];
    el.hidden = names.length === 0;
    if (names.length === 0) return;
    const key = names.join(",");
    if (key !== this.extraShown) {
      el.replaceChildren(
        ...names.flatMap((n) => {
          const dt = document.createElement("dt");
          dt.textContent = n;
          const dd = document.createElement("dd");
          dd.dataset.joint = n;
          return [dt, dd];
        }),
      );
      this.extraShown = key;
    }
    for (const dd of el.querySelectorAll("dd")) {
      setText(dd, `${fmt(joints[dd.dataset.joint] * DEG)}°`);
    }
  }

  connection(state) {
    const e = this.el;
    document.body.dataset.conn = state;
    if (state === "closed") {
      // The readouts are greyed out (style.css); the status must not claim motion.
      e.status.dataset.status = "none";
      setText(e["status-text"], "not connected: the readouts are the last known");
      e.limit.hidden = true;
    }
    e.conn.className = `pill ${state === "open" ? "ok" : state === "connecting" ? "warn" : "bad"}`;
    e.conn.textContent = { open: "connected", connecting: "connecting…", closed: "disconnected" }[state];
    e.offline.hidden = state !== "closed";
  }

  session(role, session) {
    const e = this.el;
    const driver = session ? session.driver : null;
    const count = session ? session.clients : 0;
    const key = JSON.stringify([role, driver, count]);
    if (key === this.sessionShown) return;
    this.sessionShown = key;
    document.body.dataset.role = role;
    const others = Math.max(0, count - 1);
    const watching = others ? ` · ${others} watching` : "";
    if (role === "driver") {
      e.role.className = "pill info";
      e.role.textContent = `you drive${this.tabName ? ` · tab ${this.tabName}` : ""}${watching}`;
    } else {
      e.role.className = "pill";
      const me = this.tabName ? ` (this is tab ${this.tabName})` : "";
      e.role.textContent = driver ? `viewing: ${driver.label} drives${me}` : `viewing: nobody drives${me}`;
    }
    const viewer = role !== "driver" && role !== "none";
    e["take-over"].hidden = !viewer;
    e["take-over"].textContent = driver ? "Take over" : "Drive";
    e.viewing.hidden = !viewer;
    e["viewing-text"].textContent = driver
      ? `You are watching; ${driver.label} drives. Take over to drive.`
      : "You are watching; nobody drives. Press Drive to drive.";
  }
}
