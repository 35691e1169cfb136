// The page: loads the arm's geometry, connects, and wires the inputs to the drive, and
// the workspace tools, the program editor and the teach list to the moves.

import { Api } from "./api.js";
import { Connection } from "./connection.js";
import { Drive, PITCH_FRACTION } from "./drive.js";
import { Gamepads } from "./input_gamepad.js";
import { HoldToGo } from "./input_hold.js";
import { Joystick } from "./input_joystick.js";
import { Keyboard } from "./input_keyboard.js";
import { Slider } from "./input_slider.js";
import { TargetTool } from "./input_target.js";
import { JointPanel } from "./joints.js";
import { keepFirstScreenFitted } from "./layout.js";
import { FINAL, MoveBar } from "./moves.js";
import { Panel } from "./panel.js";
import { ProgramEditor } from "./program.js";
import { StepJog } from "./steps.js";
import { openSaved } from "./storage.js";
import { Teach } from "./teach.js";
import { WorkspaceView } from "./view.js";
import { Views } from "./views.js";
import { errorText, refusalText } from "./words.js";

const $ = (id) => document.getElementById(id);

// The token (if any) is now in an HttpOnly cookie: take it out of the address bar.
if (new URLSearchParams(location.search).has("token")) {
  history.replaceState(null, "", location.pathname);
}

function toast(text, kind = "") {
  const el = document.createElement("div");
  el.className = `toast ${kind}`;
  el.textContent = text;
  const box = $("toasts");
  box.append(el);
  while (box.children.length > 4) box.firstElementChild.remove();
  setTimeout(() => el.remove(), 4500);
}

async function loadInfo() {
  const response = await fetch("/api/state", { cache: "no-store" });
  if (!response.ok) throw new Error(`${response.status}: ${await response.text()}`);
  return response.json();
}

let info;
try {
  info = await loadInfo();
} catch (error) {
  $("fault").hidden = false;
  $("fault").textContent = `Cannot load the arm: ${error.message}`;
  throw error;
}

const arm = info.arm;
const limits = info.server;
/** A spatial arm is drawn in 3D only; a planar one flat, or in 3D in its plane (V). A
 * spatial arm takes vz, and pitch_dps where its tool is on a wrist pitch joint. */
const spatial = arm.kind === "cylindrical";
const hasPitch = spatial && arm.spatial.tool === "wrist";
const axes = () => ({ z: spatial, pitch: hasPitch });
$("arm-name").textContent =
  `${info.server.arm_name} · ${info.server.backend} backend · ` +
  `ℓ1 ${Math.round(arm.l1 * 1000)} mm, ℓ2 ${Math.round(arm.l2 * 1000)} mm`;

/** This tab's short name, kept across reloads of the tab (sessionStorage): the server
 * adds it to the tab's label, so two tabs on one machine are told apart. */
function tabName() {
  const letters = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789";
  let name = "";
  try {
    name = sessionStorage.getItem("armjog:tab") || "";
  } catch {
    // no storage: a new name for each load
  }
  if (!/^[A-Z0-9]{2}$/.test(name)) {
    const bytes = crypto.getRandomValues(new Uint8Array(2));
    name = Array.from(bytes, (b) => letters[b % letters.length]).join("");
    try {
      sessionStorage.setItem("armjog:tab", name);
    } catch {
      // as above
    }
  }
  return name;
}
const tab = tabName();

const scheme = location.protocol === "https:" ? "wss:" : "ws:";
const connection = new Connection(`${scheme}//${location.host}/ws?tab=${tab}`);
const api = new Api();
const flatView = spatial ? null : new WorkspaceView($("workspace"), info);
const view = new Views(flatView);
const panel = new Panel(arm, { tabName: tab });
const pitchJoint = hasPitch ? arm.joints[arm.spatial.roles.pitch] : null;
const drive = new Drive(connection, {
  maxSpeed: arm.max_tip_speed_mps,
  jogTimeoutS: info.server.jog_timeout_s || arm.command_timeout_s,
  spatial,
  pitchDps: pitchJoint ? PITCH_FRACTION * pitchJoint.max_rate_dps : 0,
  tip: () => tip,
});
/** A refused move's reason in a user's words, or null (then the planner's message). */
const refusalWords = (answer) => refusalText(answer.refusal, arm);

let role = "none";
let session = info.session;
/** The latest telemetry, or null before the first. */
let telemetry = info.telemetry && "x" in info.telemetry ? info.telemetry : null;
/** The tip now, m: {x, y} (and z on a spatial arm). */
const tipOf = (t) => (spatial ? { x: t.x, y: t.y, z: t.z } : { x: t.x, y: t.y });
let tip = telemetry ? tipOf(telemetry) : null;
/** The tool's pitch now, deg (an arm with a wrist), or null. */
const pitchDegNow = () => (telemetry && Number.isFinite(telemetry.pitch) ? (telemetry.pitch * 180) / Math.PI : null);
if (telemetry) {
  view.update(telemetry);
  panel.update(telemetry);
}

function refreshEnabled() {
  drive.setEnabled(connection.open && role === "driver" && document.visibilityState === "visible");
  refreshButtons();
}

function stopAll() {
  drive.stop();
  steps.reset();
  const button = $("stop");
  button.classList.add("pressed");
  setTimeout(() => button.classList.remove("pressed"), 160);
}

// ------------------------------------------------------------------ speed
const slider = $("speed");
slider.max = String(arm.max_tip_speed_mps);
slider.step = String(Math.max(0.001, arm.max_tip_speed_mps / 50));
slider.value = String(Math.min(0.1, arm.max_tip_speed_mps * 0.4));
function showSpeed() {
  drive.setSpeed(Number(slider.value));
  $("speed-out").textContent = `${Math.round(drive.speed * 1000)} mm/s`;
}
slider.addEventListener("input", showSpeed);
showSpeed();
function stepSpeed(direction) {
  const step = arm.max_tip_speed_mps / 10;
  slider.value = String(Math.min(arm.max_tip_speed_mps, Math.max(Number(slider.min), drive.speed + direction * step)));
  showSpeed();
}
$("fine").addEventListener("click", () => {
  drive.fineToggle = !drive.fineToggle;
  $("fine").setAttribute("aria-pressed", String(drive.fineToggle));
});

// ------------------------------------------------------------------ the workspace's mode
// "jog": press and hold moves the tip toward the point (HoldToGo); "go": a click sets a
// target whose move is planned and drawn, and Go starts it (TargetTool).
let mode = "jog";
const HINTS = { jog: "press & hold to go there", go: "click to plan a move there, then Go" };
function setMode(next) {
  mode = next;
  document.body.dataset.mode = mode;
  $("mode-jog").setAttribute("aria-pressed", String(mode === "jog"));
  $("mode-go").setAttribute("aria-pressed", String(mode === "go"));
  $("hint").textContent = HINTS[mode];
  if (mode === "go") hold.reset();
  drive.update();
}
$("mode-jog").addEventListener("click", () => setMode("jog"));
$("mode-go").addEventListener("click", () => setMode("go"));

// ------------------------------------------------------------------ 2D or 3D
let view3dLoading = null;
/** Load the 3D view (three.js) on first use; null where WebGL is missing. */
function loadView3d() {
  if (!view3dLoading) {
    view3dLoading = import("./view3d.js").then(({ WorkspaceView3D, webglAvailable }) => {
      if (!webglAvailable()) return null;
      const deep = new WorkspaceView3D($("workspace3d"), info);
      view.attach(deep);
      window.armjog.view3d = deep;
      return deep;
    });
  }
  return view3dLoading;
}
async function setView(next) {
  if (next === "3d") {
    const deep = await loadView3d();
    if (!deep) {
      toast("The 3D view needs WebGL, which this browser does not offer", "error");
      if (!spatial) return;
    }
  }
  document.body.dataset.view = next;
  $("workspace").hidden = next !== "2d";
  $("workspace3d").hidden = next !== "3d";
  $("view-3d").setAttribute("aria-pressed", String(next === "3d"));
  if (view.deep) view.deep.setVisible(next === "3d");
  if (next === "3d") hold.reset();
  drive.update();
}
$("view-3d").hidden = spatial; // a spatial arm is always in 3D
/** The 3D view outlines the region of a spatial arm's plane, turning with the base. */
function nameRegion(grid) {
  const pitch = typeof grid.pitch === "number" ? ` at pitch ${((grid.pitch * 180) / Math.PI).toFixed(0)}°` : "";
  $("legend-region-3d-words").textContent = `reachable in the arm's plane${pitch}`;
  $("legend-region-3d").title =
    "Where the tool point can go in the arm's vertical plane, its pitch held; it turns with the base. The faint arcs sweep it round the base's range.";
}
if (spatial && info.workspace) nameRegion(info.workspace.grid);
$("legend-region-3d").hidden = !info.workspace;
/** A wrist arm's region is at one pitch: once the arm rests at another (by more than
 * REGION_PITCH_DEG), the region at that pitch is asked for and drawn. */
const REGION_PITCH_DEG = 0.5;
let regionAsked = null;
async function regionFollowsPitch(t, still) {
  const deep = view.deep;
  const grid = deep && deep.regionGrid;
  if (!still || !grid || typeof grid.pitch !== "number" || !Number.isFinite(t.pitch) || regionAsked !== null) return;
  const wanted = (t.pitch * 180) / Math.PI;
  if (Math.abs(wanted - (grid.pitch * 180) / Math.PI) <= REGION_PITCH_DEG) return;
  regionAsked = wanted;
  try {
    const answer = await api.post("/api/region", { pitch_deg: wanted });
    if (answer.ok && deep.regionGrid === grid) {
      deep.buildRegion(answer.grid);
      nameRegion(answer.grid);
    }
  } finally {
    regionAsked = null;
  }
}
$("view-3d").addEventListener("click", () => toggleView());
for (const b of document.querySelectorAll("#camera .seg")) {
  b.addEventListener("click", () => view.deep && view.deep.setView(b.dataset.camera));
}
function toggleView() {
  if (!spatial) setView(document.body.dataset.view === "3d" ? "2d" : "3d");
}

// ------------------------------------------------------------------ a spatial arm's axes
$("axis-row").hidden = !spatial;
$("slider-pitch").hidden = !hasPitch;
$("keys-3d").hidden = !spatial;
$("keys-pitch").hidden = !hasPitch;
for (const el of document.querySelectorAll(".spatial")) el.hidden = !spatial;
for (const el of document.querySelectorAll(".spatial.pitch")) el.hidden = !hasPitch;
function setFrame(next) {
  drive.frame = next;
  $("frame-base").setAttribute("aria-pressed", String(next === "base"));
  $("frame-cylindrical").setAttribute("aria-pressed", String(next === "cylindrical"));
  drive.update();
}
$("frame-base").addEventListener("click", () => setFrame("base"));
$("frame-cylindrical").addEventListener("click", () => setFrame("cylindrical"));

// ------------------------------------------------------------------ step jog
const steps = new StepJog(api, {
  tip: () => tip,
  speed: () => drive.speed,
  canStart: () => {
    if (role !== "driver" || !connection.open) return "only the driver moves the arm";
    if (moveBar.active && moveBar.move.id !== steps.moveId) return "a move is in progress: stop it first";
    return "";
  },
  toast: (text, kind) => toast(text, kind),
  describe: (answer) => refusalWords(answer) || answer.error,
  // A spatial arm's keys are forward (up) and left (left), in the jog frame chosen.
  toBase: (dx, dy) => (spatial ? drive.toBase(dy, -dx) : [dx, dy]),
  pitch: pitchDegNow,
});
function setStep(size) {
  steps.size = size;
  for (const b of document.querySelectorAll(".steps-seg .seg")) {
    b.setAttribute("aria-pressed", String(Number(b.dataset.step) === size));
  }
  document.body.dataset.step = size > 0 ? "on" : "off";
  drive.releaseAll();
}
for (const b of document.querySelectorAll(".steps-seg .seg")) {
  b.addEventListener("click", () => setStep(Number(b.dataset.step)));
}
setStep(0);

/** The step pad: one step a press with a step size chosen, else a jog while pressed. */
class StepPad {
  constructor() {
    this.held = null;
    for (const b of document.querySelectorAll(".btn-step")) {
      const dir = [Number(b.dataset.dx), Number(b.dataset.dy)];
      b.addEventListener("pointerdown", (event) => {
        if (event.button > 0) return;
        event.preventDefault();
        if (steps.active) steps.press(...dir);
        else {
          this.held = dir;
          drive.update();
        }
      });
      b.addEventListener("contextmenu", (event) => event.preventDefault());
    }
    for (const type of ["pointerup", "pointercancel"]) {
      window.addEventListener(type, () => {
        if (this.held === null) return;
        this.held = null;
        drive.update();
      });
    }
  }

  demand() {
    return this.held === null ? null : { x: this.held[0], y: this.held[1] };
  }

  reset() {
    this.held = null;
  }
}

// ------------------------------------------------------------------ gripper, trail
const hasGripper = "gripper" in arm.joints;
$("grip-open").hidden = $("grip-close").hidden = !hasGripper;
function gripper(action) {
  if (!hasGripper) return;
  if (role !== "driver") toast(errorText({ code: "not_driver" }, driveButtonText()), "error");
  else connection.send({ type: "gripper", action });
}
$("grip-open").addEventListener("click", () => gripper("open"));
$("grip-close").addEventListener("click", () => gripper("close"));
$("clear-trail").addEventListener("click", () => view.clearTrail());
$("home").addEventListener("click", () => target.home());

// ------------------------------------------------------------------ inputs
drive.add(
  new Keyboard(drive, {
    onStop: stopAll,
    onSpeedStep: stepSpeed,
    onMark: () => teach.mark(),
    onToggleMode: () => setMode(mode === "jog" ? "go" : "jog"),
    onToggleView: toggleView,
    onToggleFrame: () => setFrame(drive.frame === "base" ? "cylindrical" : "base"),
    axes,
    onGo: () => goToTarget(),
    stepping: () => steps.active,
    onStep: (dx, dy, dz, dpitch) => steps.press(dx, dy, dz, dpitch),
    onHome: () => target.home(),
    onGripper: gripper,
  }),
);
drive.add(new StepPad());
const joints = drive.add(new JointPanel($("joint-jog"), arm, drive));
drive.add(new Joystick($("joystick"), $("joystick-knob"), drive));
if (spatial) drive.add(new Slider($("slider-z"), $("slider-z").querySelector(".slider-knob"), drive, "z"));
if (hasPitch) {
  drive.add(new Slider($("slider-pitch"), $("slider-pitch").querySelector(".slider-knob"), drive, "pitch"));
}
/** A gamepad's button: Start previews the move home, and goes once it is planned. */
function gamepadPress(action) {
  if (action === "home") {
    if (target.kind === "home" && target.ready) goToTarget();
    else if (target.kind !== "home" || (target.preview && !target.preview.ok)) target.home();
    // (else the move home is being planned: the press waits for it)
  } else if (action === "open" || action === "close") gripper(action);
  else stepSpeed(action === "faster" ? 1 : -1);
}
drive.add(
  new Gamepads(drive, {
    onStop: stopAll,
    onPress: gamepadPress,
    axes,
    onChange: (name) => {
      $("gamepad").textContent = name ? `gamepad: ${name.split("(")[0].trim()}` : "no gamepad";
      $("gamepad").classList.toggle("on", Boolean(name));
    },
  }),
);
const hold = drive.add(
  new HoldToGo(view, drive, () => tip, () => mode === "jog" && document.body.dataset.view === "2d"),
);

$("stop").addEventListener("pointerdown", (event) => {
  event.preventDefault();
  stopAll();
});
$("stop").addEventListener("click", stopAll);
$("take-over").addEventListener("click", () => connection.send({ type: "take_over" }));

document.addEventListener("visibilitychange", () => {
  // A hidden page stops the arm, a move in progress (even a paused one) included.
  if (document.visibilityState !== "visible" && role === "driver") connection.send({ type: "stop" });
  refreshEnabled();
});

// ------------------------------------------------------------------ moves
const moveBar = new MoveBar(
  connection,
  view,
  {
    bar: $("move-bar"),
    name: $("move-name"),
    state: $("move-state"),
    detail: $("move-detail"),
    fill: $("move-fill"),
    pause: $("move-pause"),
    stop: $("move-stop"),
  },
  {
    onEnd: (move) => {
      target.moveEnded(move);
      steps.moveEnded(move);
      if (move.kind === "program") editor.ran();
      if (move.state === "cancelled" && move.reason) toast(`${move.name}: cancelled by ${move.reason}`);
      refreshButtons();
    },
  },
);
// The keyframes and the program text are kept in this browser, per arm, across reloads.
const saved = openSaved(info, {
  onError: () => toast("This browser does not keep the keyframes and the program across a reload (storage off or full)", "error"),
});
const target = new TargetTool(
  view,
  api,
  {
    card: $("target-card"),
    text: $("target-text"),
    detail: $("target-detail"),
    detailText: $("target-detail-text"),
    go: $("target-go"),
    clear: $("target-clear"),
  },
  {
    enabled: () => mode === "go" && document.body.dataset.view === "2d",
    speed: () => drive.speed,
    onChange: () => {
      refreshButtons();
      keepClearOfStop($("target-card"));
    },
    words: refusalWords,
  },
);
$("typed-target").addEventListener("submit", (event) => {
  event.preventDefault();
  const x = Number($("typed-x").value) / 1000;
  const y = Number($("typed-y").value) / 1000;
  if (!Number.isFinite(x) || !Number.isFinite(y)) return;
  if (!spatial) {
    target.typed(x, y);
    return;
  }
  const zText = $("typed-z").value.trim();
  const z = zText === "" ? (tip ? tip.z : NaN) : Number(zText) / 1000; // empty: the height now
  const pitchText = hasPitch ? $("typed-pitch").value.trim() : "";
  const pitch = pitchText === "" ? null : Number(pitchText);
  if (Number.isFinite(z) && (pitch === null || Number.isFinite(pitch))) target.typed(x, y, z, pitch);
});
const editor = new ProgramEditor(
  api,
  view,
  {
    text: $("program-text"),
    file: $("program-file"),
    open: $("program-open"),
    save: $("program-save"),
    run: $("program-run"),
    summary: $("program-summary"),
    problems: $("program-problems"),
    steps: $("program-steps"),
  },
  {
    maxBytes: limits.max_program_bytes,
    maxNameChars: limits.max_name_chars,
    tip: () => tip,
    onChange: () => refreshButtons(),
    toast,
    saved: saved.program,
  },
);
$("program-run").addEventListener("click", () => editor.run());
$("program-example").addEventListener("click", () => {
  editor.setText(exampleProgram(tip || { x: 0, y: arm.l1 + arm.l2 * 0.5 }), "example.program.toml");
});
const teach = new Teach(
  api,
  view,
  {
    mark: $("mark"),
    gripper: $("mark-gripper"),
    gripperRow: $("mark-gripper-row"),
    wait: $("mark-wait"),
    list: $("keyframes"),
    count: $("keyframe-count"),
    clear: $("teach-clear"),
    name: $("teach-name"),
    save: $("teach-save"),
    edit: $("teach-edit"),
  },
  {
    tip: () => tip,
    spatial,
    pitch: hasPitch ? pitchDegNow : null,
    speed: () => drive.speed,
    hasGripper: "gripper" in arm.joints,
    maxKeyframes: limits.max_keyframes,
    maxWaitS: limits.max_wait_s,
    maxNameChars: limits.max_name_chars,
    reach: arm.l1 + arm.l2,
    toast,
    saved: saved.teach,
    onProgram: (text, filename) => {
      editor.setText(text, filename);
      selectTab("program");
    },
  },
);

function goToTarget() {
  if (role === "driver" && !moveBar.active) target.go();
}

/** On a phone STOP is pinned over the bottom of the screen: scroll the target card out
 * from under it when it shows or grows. */
function keepClearOfStop(el) {
  if (el.hidden || getComputedStyle($("stop")).position !== "fixed") return;
  const below = el.getBoundingClientRect().bottom - $("stop").getBoundingClientRect().top + 8;
  if (below > 0) window.scrollBy(0, below);
}

/** Enable what this page may do now: only the driver starts moves, one at a time. */
function refreshButtons() {
  const driving = role === "driver" && connection.open;
  const why = driving ? "" : "only the driver can start moves; take over to drive";
  const busy = moveBar.active ? "a move is in progress: stop it first" : "";
  const go = $("target-go");
  go.disabled = !driving || !target.ready || moveBar.active;
  go.title = why || busy;
  const run = $("program-run");
  run.disabled = !driving || !editor.ready || moveBar.active;
  run.title = why || busy || (editor.ready ? "run the program" : "the program has problems, or none yet");
}

/** A program around `centre` (m) that fits a small arm: a square, then a circle (a
 * spatial arm's at the tip's height, in the horizontal plane). */
function exampleProgram(centre) {
  const reach = arm.l1 + arm.l2;
  const h = Math.round(reach * 0.06 * 1000) / 1000; // half the side, m
  const r4 = (v) => Math.round(v * 10000) / 10000;
  const [cx, cy] = [r4(centre.x), r4(centre.y - h)];
  const z = spatial && centre.z !== undefined ? `, ${r4(centre.z)}` : "";
  const p = (x, y) => `[${r4(x)}, ${r4(y)}${z}]`;
  const where = spatial ? "to the right of where the tip was, at its height" : "below where the tip was";
  return `# A square and a circle ${where}. Positions in m, speeds in m/s.
[program]
name = "example"
speed_mps = ${r4(Math.min(0.1, arm.max_tip_speed_mps * 0.5))}
corner_m = ${r4(h / 10)}

[[step]]
move_to = ${p(cx - h, cy + h)}

[[step]]
waypoints = [${p(cx + h, cy + h)}, ${p(cx + h, cy - h)}, ${p(cx - h, cy - h)}, ${p(cx - h, cy + h)}]

[[step]]
wait_s = 0.5

[[step]]
line_to = ${p(cx, cy + h)}

[[step]]
arc = { center = ${p(cx, cy)}, sweep_deg = -360 }

[[step]]
move_to = ${p(centre.x, centre.y)}
`;
}

// ------------------------------------------------------------------ tabs
const TABS = ["readouts", "jog", "program", "teach"];
function selectTab(name) {
  for (const t of TABS) {
    $(`tab-${t}`).setAttribute("aria-selected", String(t === name));
    $(`panel-${t}`).hidden = t !== name;
  }
}
for (const t of TABS) $(`tab-${t}`).addEventListener("click", () => selectTab(t));

if (info.move && FINAL.includes(info.move.state)) {
  moveBar.over(info.move); // over before this page loaded: not shown, its path not drawn
} else if (info.move) {
  moveBar.started(info.move, info.move.path || []);
}
editor.restore();
teach.restore();

// ------------------------------------------------------------------ the socket
const recentErrors = new Map();
let resting = false;
connection.addEventListener("open", () => panel.connection("open"));
connection.addEventListener("close", () => {
  role = "none";
  panel.connection("closed");
  panel.session(role, session);
  moveBar.setRole(role);
  refreshEnabled();
});
connection.addEventListener("welcome", ({ detail }) => {
  role = detail.role;
  panel.session(role, session);
  moveBar.setRole(role);
  refreshEnabled();
});
connection.addEventListener("client_key", ({ detail }) => api.setKey(detail));
connection.addEventListener("role", ({ detail }) => {
  role = detail.role;
  toast(detail.reason, "role");
  panel.session(role, session);
  moveBar.setRole(role);
  refreshEnabled();
});
connection.addEventListener("move", ({ detail }) => {
  moveBar.started(detail.move, detail.path);
  refreshButtons();
});
connection.addEventListener("state", ({ detail }) => {
  const t = detail.telemetry;
  telemetry = t;
  tip = tipOf(t);
  session = detail.session;
  view.update(t);
  panel.update(t);
  joints.update(t.joints);
  panel.session(role, session);
  const wasActive = moveBar.active;
  moveBar.update(detail.move);
  if (wasActive !== moveBar.active) refreshButtons();
  // Where the arm came to rest somewhere new, the previews are planned again from there.
  const still = t.alpha_rate === 0 && t.beta_rate === 0 && !moveBar.active;
  regionFollowsPitch(t, still && t.status === "stopped");
  if (still && !resting) {
    target.tipMoved(tip);
    editor.tipMoved(tip);
  }
  resting = still;
});
connection.addEventListener("error", ({ detail }) => {
  const now = performance.now();
  if (now - (recentErrors.get(detail.code) || -1e9) < 2000) return;
  recentErrors.set(detail.code, now);
  const text = errorText(detail, driveButtonText());
  toast(detail.stopped ? `${text} (the arm was stopped)` : text, "error");
});

/** What the button to drive says now ("Take over" while someone drives, else "Drive"). */
function driveButtonText() {
  return session && session.driver ? "Take over" : "Drive";
}

panel.connection("connecting");
panel.session(role, session);
refreshButtons();
connection.connect();

// For the browser tests and for poking around in the console (view: the flat drawing;
// view3d: the 3D one, once loaded).
window.armjog = {
  connection, drive, view: flatView, views: view, view3d: null, setView, panel, api, target, editor, teach, moveBar, setMode, selectTab, saved, steps, joints, tab,
};
if (spatial) setView("3d");
// On a phone, STOP pinned at the bottom covers no control of the first screen.
keepFirstScreenFitted({ flat: !spatial });
