// What the server reports, in a user's words: the limits (config keys such as
// "joints.alpha.max_deg"), why a target cannot be reached (the server's `refusal`), and
// the socket's errors (whose messages are written for other programs).

const mm = (m) => `${Math.round(m * 1000)} mm`;
const deg = (d) => `${Math.round(d)}°`;

/** α and β by their letters; other joints by name. */
export function jointName(joint) {
  return { alpha: "α", beta: "β" }[joint] || joint;
}

/**
 * Every limit name the jog loop reports, in words, with its value from the arm's config
 * (`arm`: /api/state's arm block). A name not known here still gets words: the config
 * key, said to be a limit of the arm file.
 */
export function limitText(name, arm) {
  if (!name) return "";
  const joint = /^joints\.(\w+)\.(min|max)_deg$/.exec(name);
  if (joint) {
    const [, j, side] = joint;
    const value = arm.joints[j] ? arm.joints[j][`${side}_deg`] : null;
    const where = side === "min" ? "minimum" : "maximum";
    return `${jointName(j)} at its ${where}${value === null ? "" : ` (${deg(value)})`}`;
  }
  const rate = /^joints\.(\w+)\.max_(rate_dps|accel_dps2)$/.exec(name);
  if (rate) {
    const what = rate[2] === "rate_dps" ? "speed" : "acceleration";
    return `${jointName(rate[1])} at its ${what} limit`;
  }
  const motor = /^joints\.(\w+)\.(raw|pulse)_(min|max)(_us)?$/.exec(name);
  if (motor) {
    const where = motor[3] === "min" ? "low" : "high";
    return `${jointName(motor[1])}'s motor at the ${where} end of its calibrated range`;
  }
  switch (name) {
    case "no_going_back":
      return "held: the only motion left would take the tip back against the command";
    case "reach":
      return "reach: the arm is fully stretched or folded";
    case "workspace":
      return "edge of the reachable area (a joint, the reach, the floor or the box)";
    case "workspace.floor_m":
      return `floor (the tip stays above ${mm(arm.floor_m || 0)})`;
    case "workspace.box":
      return "edge of the allowed box";
    case "workspace.keep_out_radius_m":
      return `keep-out: the tip stays ${mm(arm.keep_out_radius_m || 0)} from the base's axis`;
    case "workspace.max_tip_speed_mps":
      return `tip speed limit (${mm(arm.max_tip_speed_mps)}/s)`;
    case "workspace.max_tip_accel_mps2":
      return "tip acceleration limit";
    case "joint_rate":
      return "a joint at its speed limit";
    case "joint_accel":
      return "a joint at its acceleration limit";
    case "arm.link_angle_min_deg":
      return `links at their smallest angle${arm.link_angle_min_deg == null ? "" : ` (${deg(arm.link_angle_min_deg)})`}`;
    case "arm.link_angle_max_deg":
      return `links at their largest angle${arm.link_angle_max_deg == null ? "" : ` (${deg(arm.link_angle_max_deg)})`}`;
    default:
      return `a limit of the arm file (${name})`;
  }
}

/** The active limits of a telemetry: its `limits` list where the loop sends one, else
 * its one `limit`; each once, in words. */
export function limitsText(t, arm) {
  const names = Array.isArray(t.limits) && t.limits.length ? t.limits : t.limit ? [t.limit] : [];
  return [...new Set(names)].map((n) => limitText(n, arm)).join(" · ");
}

/** Why the tip cannot go to a target, from the server's `refusal` ({limit, ...}), or
 * null when there is none (the planner's message is all there is). */
export function refusalText(refusal, arm) {
  if (!refusal || typeof refusal !== "object") return null;
  const { limit } = refusal;
  if (refusal.on_the_way) {
    const what = limit ? limitText(limit, arm) : "a limit";
    return `the point is allowed, but the straight way there is blocked (${what}); try a point in between`;
  }
  if (limit === "reach" && refusal.from === "shoulder") {
    // a spatial arm: its reach is about the shoulder, swept round the base
    const at = (refusal.nearest_m || []).map((v) => Math.round(v * 1000)).join(", ");
    const where = refusal.side === "max" ? "too far from the shoulder" : "too close to the shoulder";
    return `${where}: the nearest point the tip reaches is ${mm(refusal.gap_m)} away, at (${at}) mm`;
  }
  if (limit === "reach" && refusal.side === "max") {
    return `too far: the arm reaches ${mm(refusal.bound_m)} from its base (this point: ${mm(refusal.distance_m)})`;
  }
  if (limit === "reach") {
    return `too close to the base: the tip comes no nearer than ${mm(refusal.bound_m)} (this point: ${mm(refusal.distance_m)})`;
  }
  if (limit === "workspace.floor_m") return `below the floor: the tip stays above ${mm(refusal.bound_m)}`;
  if (limit === "workspace.box" && refusal.box) {
    const b = refusal.box;
    const z = b.z_min_m == null ? "" : `, z ${mm(b.z_min_m)} to ${mm(b.z_max_m)}`;
    return `outside the allowed box (x ${mm(b.x_min_m)} to ${mm(b.x_max_m)}, y ${mm(b.y_min_m)} to ${mm(b.y_max_m)}${z})`;
  }
  const joint = /^joints\.(\w+)\.(min|max)_deg$/.exec(limit || "");
  if (joint) {
    const [, j, side] = joint;
    const range = arm.joints[j] ? ` (it turns ${deg(arm.joints[j].min_deg)} to ${deg(arm.joints[j].max_deg)})` : "";
    return `out of the joints' range: ${jointName(j)} would have to be ${deg(refusal.would_deg)}, ${side === "min" ? "below" : "above"} its ${side === "min" ? "minimum" : "maximum"}${range}`;
  }
  const link = /^arm\.link_angle_(min|max)_deg$/.exec(limit || "");
  if (link) {
    const most = link[1] === "min" ? "at least" : "at most";
    return `the links would have to be at ${deg(refusal.would_deg)} to each other; the arm allows ${most} ${deg(refusal.bound_deg)}`;
  }
  return limit ? limitText(limit, arm) : null;
}

/**
 * A socket error, in the page's words: the server's messages speak the protocol ("send
 * take_over to drive"); the page's buttons say "Drive" (nobody drives) and "Take over".
 * `driveButton` is the button's text when the message does not say who drives.
 */
export function errorText(detail, driveButton) {
  switch (detail.code) {
    case "not_driver": {
      const message = detail.message || "";
      const button = /\(nobody drives\)/.test(message) ? "Drive" : / drives\)/.test(message) ? "Take over" : driveButton;
      return `You are watching: press ${button} to drive.`;
    }
    case "rate_limited":
      return "This page sent too many messages at once; some were dropped.";
    case "move_stopped":
      return "The move was stopped: nothing came from this page for too long.";
    case "too_many_clients":
      return "Too many pages are connected to the arm: close one and reload.";
    default:
      return detail.message;
  }
}
