// "Click to go": in this mode a click or tap on the workspace sets a target. The page
// asks the server for the move there (POST /api/target/preview): the planned path is
// drawn, with its duration, or the reason it cannot be reached. Go (the button, or
// Enter) starts it (POST /api/target/go, driver only); the arm then follows the path
// by itself until it arrives, and a jog, STOP or Pause interrupts it as any move.
// Dragging moves the target; the path is asked for when the pointer is let go.

/** The tip must have moved this far from a preview's start for it to be redone, m. */
export const REPLAN_M = 0.002;

const mm = (v) => Math.round(v * 1000);

export class TargetTool {
  constructor(view, api, els, { enabled, speed, onChange }) {
    this.view = view;
    this.api = api;
    this.els = els; // {card, text, go, clear}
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
    this.target = { x: world.x, y: world.y };
    this.preview = null;
    this.seq += 1; // any answer on its way is for an older target
    this.view.setTarget(this.target, "goal");
    this.view.setOverlay("target", null);
    this.show(`Target (${mm(world.x)}, ${mm(world.y)}) mm`, "");
  }

  /** Ask for the path to the target from where the arm is now. */
  async requestPreview() {
    if (this.target === null) return;
    const seq = ++this.seq;
    const { x, y } = this.target;
    this.preview = null;
    this.show(`Target (${mm(x)}, ${mm(y)}) mm · planning…`, "");
    const answer = await this.api.post("/api/target/preview", { x, y, speed_mps: this.speed() });
    if (seq !== this.seq) return; // a newer target or a clear came meanwhile
    this.preview = answer;
    if (answer.ok) {
      this.view.setTarget(this.target, "goal");
      this.view.setOverlay("target", { points: answer.path });
      const how = answer.routed ? "partly through joint space" : "a straight line";
      this.show(`Target (${mm(x)}, ${mm(y)}) mm · ${answer.duration_s.toFixed(1)} s · ${how}`, "ok");
    } else {
      this.view.setTarget(this.target, "refused");
      this.view.setOverlay("target", null);
      this.show(`Cannot go to (${mm(x)}, ${mm(y)}) mm: ${answer.error}`, "refused");
    }
  }

  /** A preview that can be gone to. */
  get ready() {
    return Boolean(this.preview && this.preview.ok) && !this.going;
  }

  async go() {
    if (!this.ready) return null;
    const { x, y } = this.target;
    this.going = true;
    this.onChange();
    const answer = await this.api.post(
      "/api/target/go",
      { x, y, speed_mps: this.speed() },
      { driver: true },
    );
    this.going = false;
    if (answer.ok) {
      this.goingId = answer.move.id;
      this.goingTarget = this.target;
      this.view.setOverlay("target", null); // the move's own path is drawn now
      this.show(`Going to (${mm(x)}, ${mm(y)}) mm · ${answer.duration_s.toFixed(1)} s`, "ok");
    } else {
      this.show(`Not started: ${answer.error}`, "refused");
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
    this.target = null;
    this.preview = null;
    this.pointer = null;
    this.view.setTarget(null);
    this.view.setOverlay("target", null);
    this.els.card.hidden = true;
    this.onChange();
  }

  show(text, kind) {
    this.els.card.hidden = false;
    this.els.card.dataset.kind = kind;
    this.els.text.textContent = text;
    this.onChange();
  }
}
