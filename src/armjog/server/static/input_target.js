// "Click to go": in this mode a click or tap on the workspace sets a target. The page
// asks the server for the move there (POST /api/target/preview): the planned path is
// drawn, with its duration, or the reason it cannot be reached. Go (the button, or
// Enter) starts it (POST /api/target/go, driver only); the arm then follows the path
// by itself until it arrives, and a jog, STOP or Pause interrupts it as any move.
// Dragging moves the target; the path is asked for when the pointer is let go.
// A target can also be typed (`typed`), and Home (`home`) is the same for the arm
// file's start pose (POST /api/home/preview, /api/home/go). A refusal is said in a
// user's words (`words`, from the server's `refusal`), the planner's own message
// behind a "details" toggle.

/** The tip must have moved this far from a preview's start for it to be redone, m. */
export const REPLAN_M = 0.002;

const mm = (v) => Math.round(v * 1000);

/** "(x, y) mm", "(x, y, z) mm", with ", pitch p°" where one is asked for. */
function where(t) {
  const xyz = t.z === undefined ? [t.x, t.y] : [t.x, t.y, t.z];
  const pitch = t.pitch_deg === undefined ? "" : `, pitch ${Math.round(t.pitch_deg)}°`;
  return `(${xyz.map(mm).join(", ")}) mm${pitch}`;
}

export class TargetTool {
  constructor(view, api, els, { enabled, speed, onChange, words = () => null }) {
    this.view = view;
    this.api = api;
    this.els = els; // {card, text, detail, detailText, go, clear}
    this.words = words; // (answer) => the refusal in a user's words, or null
    this.kind = "target"; // or "home"
    this.enabled = enabled; // () => true in "Click to go" mode
    this.speed = speed; // () => cruise speed, m/s
    this.onChange = onChange; // called when the preview changes
    this.pointer = null;
    this.target = null; // {x, y}, m
    this.preview = null; // the server's answer, or null while asking
    this.seq = 0;
    this.going = false; // a go request is on its way
    this.goingId = null; // the id of the move this tool started, until it ends
    this.goingTarget = null; // the target it went to
    view.onPointer((type, event, world) => this.onViewPointer(type, event, world));
    els.go.addEventListener("click", () => this.go());
    if (els.detail) {
      els.detail.addEventListener("click", () => {
        const open = els.detailText.hidden;
        els.detailText.hidden = !open;
        els.detail.setAttribute("aria-expanded", String(open));
        els.detail.textContent = open ? "hide details" : "details";
        this.onChange();
      });
    }
    els.clear.addEventListener("click", () => this.clear());
  }

  onViewPointer(type, event, world) {
    if (type === "down") {
      if (this.pointer !== null || event.button > 0 || !this.enabled()) return false;
      this.pointer = event.pointerId;
      this.setTarget(world);
      return true;
    }
    if (event.pointerId !== this.pointer) return false;
    if (type === "move") {
      this.setTarget(world);
    } else {
      this.pointer = null;
      this.requestPreview();
    }
    return true;
  }

  setTarget(world) {
    this.kind = "target";
    this.target = { x: world.x, y: world.y };
    if (world.z !== undefined) this.target.z = world.z;
    if (world.pitch_deg !== undefined && world.pitch_deg !== null) this.target.pitch_deg = world.pitch_deg;
    this.preview = null;
    this.seq += 1; // any answer on its way is for an older target
    this.view.setTarget(this.target, "goal");
    this.view.setOverlay("target", null);
    this.show(`${this.name()}`, "");
  }

  /** A typed target (m; on a spatial arm with z, and the tool's pitch in degrees or
   * null to keep it): previewed at once. */
  typed(x, y, z = undefined, pitchDeg = null) {
    this.setTarget({ x, y, z, pitch_deg: pitchDeg });
    return this.requestPreview();
  }

  /** Home: preview the move to the arm file's start pose. */
  home() {
    this.setTarget(this.target || { x: 0, y: 0 });
    this.kind = "home";
    this.view.setTarget(null);
    this.show("Home (the start pose) · planning…", "");
    return this.requestPreview();
  }

  /** What the card calls the target. */
  name() {
    if (this.kind === "home") return "Home (the start pose)";
    return `Target ${where(this.target)}`;
  }

  /** Ask for the path to the target from where the arm is now. */
  async requestPreview() {
    if (this.target === null) return;
    const seq = ++this.seq;
    this.preview = null;
    this.show(`${this.name()} · planning…`, "");
    const speed = { speed_mps: this.speed() };
    const answer =
      this.kind === "home"
        ? await this.api.post("/api/home/preview", speed)
        : await this.api.post("/api/target/preview", { ...this.target, ...speed });
    if (seq !== this.seq) return; // a newer target or a clear came meanwhile
    this.preview = answer;
    if (answer.ok && answer.target) {
      const [x, y, z] = answer.target;
      this.target = z === undefined ? { ...this.target, x, y } : { ...this.target, x, y, z };
    }
    if (answer.ok) {
      this.view.setTarget(this.target, "goal");
      this.view.setOverlay("target", { points: answer.path });
      const how = answer.routed ? "partly through joint space" : "a straight line";
      this.show(`${this.name()} · ${answer.duration_s.toFixed(1)} s · ${how}`, "ok");
    } else {
      this.view.setTarget(this.kind === "home" ? null : this.target, "refused");
      this.view.setOverlay("target", null);
      this.refused(this.kind === "home" ? "Cannot go home" : `Cannot go to ${where(this.target)}`, answer);
    }
  }

  /** Show a refusal: the user's words first, the planner's message as the detail. */
  refused(head, answer) {
    const words = this.words(answer);
    this.show(`${head}: ${words || answer.error}`, "refused", words ? answer.error : "");
  }

  /** A preview that can be gone to. */
  get ready() {
    return Boolean(this.preview && this.preview.ok) && !this.going;
  }

  async go() {
    if (!this.ready) return null;
    const goal = this.target;
    const home = this.kind === "home";
    this.going = true;
    this.onChange();
    const speed = { speed_mps: this.speed() };
    const answer = home
      ? await this.api.post("/api/home/go", speed, { driver: true })
      : await this.api.post("/api/target/go", { ...goal, ...speed }, { driver: true });
    this.going = false;
    if (answer.ok) {
      this.goingId = answer.move.id;
      this.goingTarget = this.target;
      this.view.setOverlay("target", null); // the move's own path is drawn now
      const to = home ? "home" : `to ${where(goal)}`;
      this.show(`Going ${to} · ${answer.duration_s.toFixed(1)} s`, "ok");
    } else {
      this.refused("Not started", answer);
    }
    this.onChange();
    return answer;
  }

  /** A move ended: if it was ours and got there, its target is done with (unless a new
   * one was set meanwhile). */
  moveEnded(move) {
    if (move.kind === "go_to" && move.id === this.goingId) {
      this.goingId = null;
      if (move.state === "finished" && this.target === this.goingTarget) this.clear();
    }
  }

  /** The arm rests somewhere else than where the preview started: plan again. */
  tipMoved(tip) {
    const p = this.preview;
    if (!p || !p.start || this.pointer !== null || this.going || this.goingId) return;
    if (Math.hypot(tip.x - p.start[0], tip.y - p.start[1]) > REPLAN_M) this.requestPreview();
  }

  clear() {
    this.seq += 1;
    this.kind = "target";
    this.target = null;
    this.preview = null;
    this.pointer = null;
    this.view.setTarget(null);
    this.view.setOverlay("target", null);
    this.els.card.hidden = true;
    this.onChange();
  }

  show(text, kind, detail = "") {
    const { card, text: line, detail: box, detailText } = this.els;
    card.hidden = false;
    card.dataset.kind = kind;
    line.textContent = text;
    if (box) {
      box.hidden = !detail;
      box.textContent = "details";
      box.setAttribute("aria-expanded", "false");
      detailText.hidden = true;
      detailText.textContent = detail;
    }
    this.onChange();
  }
}
