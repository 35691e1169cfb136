// The page: loads the arm's geometry, connects, and wires the inputs to the drive.

import { Connection } from "./connection.js";
import { Drive } from "./drive.js";
import { Gamepads } from "./input_gamepad.js";
import { HoldToGo } from "./input_hold.js";
import { Joystick } from "./input_joystick.js";
import { Keyboard } from "./input_keyboard.js";
import { Panel } from "./panel.js";
import { WorkspaceView } from "./view.js";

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
$("arm-name").textContent =
  `${info.server.arm_name} · ${info.server.backend} backend · ` +
  `ℓ1 ${Math.round(arm.l1 * 1000)} mm, ℓ2 ${Math.round(arm.l2 * 1000)} mm`;

const scheme = location.protocol === "https:" ? "wss:" : "ws:";
const connection = new Connection(`${scheme}//${location.host}/ws`);
const view = new WorkspaceView($("workspace"), info);
const panel = new Panel(arm);
const drive = new Drive(connection, { maxSpeed: arm.max_tip_speed_mps });

let role = "none";
let session = info.session;
let tip = info.telemetry && "x" in info.telemetry ? { x: info.telemetry.x, y: info.telemetry.y } : null;
if (info.telemetry && "x" in info.telemetry) {
  view.update(info.telemetry);
  panel.update(info.telemetry);
}

function refreshEnabled() {
  drive.setEnabled(connection.open && role === "driver" && document.visibilityState === "visible");
}

function stopAll() {
  drive.stop();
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

// ------------------------------------------------------------------ inputs
drive.add(new Keyboard(drive, { onStop: stopAll, onSpeedStep: stepSpeed }));
drive.add(new Joystick($("joystick"), $("joystick-knob"), drive));
drive.add(
  new Gamepads(drive, {
    onStop: stopAll,
    onChange: (name) => {
      $("gamepad").textContent = name ? `gamepad: ${name.split("(")[0].trim()}` : "no gamepad";
      $("gamepad").classList.toggle("on", Boolean(name));
    },
  }),
);
drive.add(new HoldToGo(view, drive, () => tip));

$("stop").addEventListener("pointerdown", (event) => {
  event.preventDefault();
  stopAll();
});
$("stop").addEventListener("click", stopAll);
$("take-over").addEventListener("click", () => connection.send({ type: "take_over" }));

document.addEventListener("visibilitychange", () => {
  if (document.visibilityState !== "visible" && role === "driver") connection.send({ type: "stop" });
  refreshEnabled();
});

// ------------------------------------------------------------------ the socket
const recentErrors = new Map();
connection.addEventListener("open", () => panel.connection("open"));
connection.addEventListener("close", () => {
  role = "none";
  panel.connection("closed");
  panel.session(role, session);
  refreshEnabled();
});
connection.addEventListener("welcome", ({ detail }) => {
  role = detail.role;
  panel.session(role, session);
  refreshEnabled();
});
connection.addEventListener("role", ({ detail }) => {
  role = detail.role;
  toast(detail.reason, "role");
  panel.session(role, session);
  refreshEnabled();
});
connection.addEventListener("state", ({ detail }) => {
  const t = detail.telemetry;
  tip = { x: t.x, y: t.y };
  session = detail.session;
  view.update(t);
  panel.update(t);
  panel.session(role, session);
});
connection.addEventListener("error", ({ detail }) => {
  const now = performance.now();
  if (now - (recentErrors.get(detail.code) || -1e9) < 2000) return;
  recentErrors.set(detail.code, now);
  toast(detail.stopped ? `${detail.message} (the arm was stopped)` : detail.message, "error");
});

panel.connection("connecting");
panel.session(role, session);
connection.connect();

// For the browser tests and for poking around in the console.
window.armjog = { connection, drive, view, panel };
