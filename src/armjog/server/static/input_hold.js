// Press and hold on the workspace: the tip moves toward the point under the finger or
// the mouse at the set speed, slowing down over the last SLOW_TIME_S of the way (the
// speed falls in proportion to the distance, so it settles without overshoot);
// dragging moves the point; letting go stops. This is the workspace's "Hold to jog"
// mode; in "Click to go" mode the view's pointer events go to the TargetTool instead
// (input_target.js), and this one ignores them.

/** The speed falls in proportion to the distance within speed × SLOW_TIME_S of the point. */
export const SLOW_TIME_S = 0.3;

/** The slow-down distance is at least this, m. */
export const MIN_SLOW_RADIUS_M = 0.004;

/** Closer than this, m, the tip is there: the demand is zero (held, not moving). */
export const ARRIVED_M = 0.0005;

export class HoldToGo {
  constructor(view, drive, tip, enabled = () => true) {
    this.view = view;
    this.drive = drive;
    this.tip = tip; // () => {x, y} of the latest state, m
    this.enabled = enabled; // () => true in "Hold to jog" mode
    this.pointer = null;
    this.target = null;
    view.onPointer((type, event, world) => this.onViewPointer(type, event, world));
  }

  onViewPointer(type, event, world) {
    if (type === "down") {
      if (this.pointer !== null || event.button > 0 || !this.enabled()) return false;
      this.pointer = event.pointerId;
      this.target = world;
      this.view.setTarget(world);
      this.drive.update();
      return true;
    }
    if (event.pointerId !== this.pointer) return false;
    if (type === "move") {
      this.target = world;
      this.view.setTarget(world);
    } else {
      this.reset();
      this.drive.update();
    }
    return true;
  }

  demand() {
    if (this.target === null) return null;
    const tip = this.tip();
    if (tip === null) return { x: 0, y: 0 };
    const dx = this.target.x - tip.x;
    const dy = this.target.y - tip.y;
    const d = Math.hypot(dx, dy);
    if (d < ARRIVED_M) return { x: 0, y: 0 };
    const slow = Math.max(MIN_SLOW_RADIUS_M, this.drive.effectiveSpeed() * SLOW_TIME_S);
    const m = Math.min(1, d / slow);
    return { x: (dx / d) * m, y: (dy / d) * m };
  }

  reset() {
    const held = this.pointer !== null;
    this.pointer = null;
    this.target = null;
    if (held) this.view.setTarget(null);
  }
}
