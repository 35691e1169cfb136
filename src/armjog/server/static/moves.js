// The move in progress (a program or a go-to): its bar on the workspace with progress,
// Pause/Resume and Stop, its path drawn, and the heartbeat.
//
// The server describes the move in every state message ({id, kind, name, state, step,
// steps, label, progress, ...}; state is running, pausing, paused, stopping, then
// finished, stopped or cancelled) and announces a new one with its path ("move"). Pause,
// resume and stop are socket messages (program_pause, program_resume, program_stop), the
// driver's only. A move holds no jog, so the jog watchdog cannot tell whether this page
// is still there: while a move is in progress the driver's page sends "alive"
// ALIVE_HZ times a second, and the server stops the move if they stop coming.

export const ALIVE_HZ = 4;

/** A finished move's bar stays this long, ms. */
const LINGER_MS = 4000;

export const FINAL = ["finished", "stopped", "cancelled"];

export const MOVE_STATE_TEXT = {
  running: "running",
  pausing: "pausing…",
  paused: "paused",
  stopping: "stopping…",
  finished: "finished",
  stopped: "stopped",
  cancelled: "cancelled",
};

export class MoveBar {
  constructor(connection, view, els, { onEnd = () => {} } = {}) {
    this.connection = connection;
    this.view = view;
    this.els = els; // {bar, name, state, detail, fill, pause, stop}
    this.onEnd = onEnd;
    this.move = null;
    this.role = "none";
    this.pathId = null;
    this.endedId = null;
    this.hideTimer = null;
    this.lingering = false;
    els.pause.addEventListener("click", () => this.togglePause());
    els.stop.addEventListener("click", () => this.send("program_stop"));
    setInterval(() => {
      if (this.active && this.role === "driver") this.connection.send({ type: "alive" });
    }, 1000 / ALIVE_HZ);
  }

  /** A move is in progress (not ended). */
  get active() {
    return this.move !== null && !FINAL.includes(this.move.state);
  }

  get paused() {
    return this.active && (this.move.state === "paused" || this.move.state === "pausing");
  }

  send(type) {
    if (this.role === "driver") this.connection.send({ type });
  }

  togglePause() {
    this.send(this.paused ? "program_resume" : "program_pause");
  }

  /** A move that was over before this page loaded: not shown, not drawn. */
  over(move) {
    this.endedId = move.id;
    this.move = move;
    this.render();
  }

  /** A move started (the "move" message, or GET /api/state's move with its path). */
  started(move, path) {
    this.pathId = move.id;
    this.view.setOverlay("move", { points: path });
    this.update(move);
  }

  setRole(role) {
    this.role = role;
    this.render();
  }

  /** The move from a state message (or null). */
  update(move) {
    const before = this.move;
    this.move = move;
    if (move && FINAL.includes(move.state) && this.endedId !== move.id) {
      this.endedId = move.id;
      this.lingering = true;
      clearTimeout(this.hideTimer);
      this.hideTimer = setTimeout(() => {
        this.lingering = false;
        if (this.pathId === move.id) this.view.setOverlay("move", null);
        this.render();
      }, LINGER_MS);
      if (before && before.id === move.id) this.onEnd(move);
    }
    this.render();
  }

  render() {
    const m = this.move;
    const { bar } = this.els;
    const state = m ? m.state : "none";
    if (document.body.dataset.move !== state) document.body.dataset.move = state;
    const live = m !== null && !FINAL.includes(m.state);
    const hidden = !(live || (m !== null && this.lingering && this.endedId === m.id));
    if (bar.hidden !== hidden) bar.hidden = hidden;
    if (!m) return;
    if (bar.dataset.state !== m.state) bar.dataset.state = m.state;
    setText(this.els.name, m.kind === "program" ? `Program: ${m.name}` : m.name);
    setText(this.els.state, MOVE_STATE_TEXT[m.state] || m.state);
    let detail;
    if (FINAL.includes(m.state)) {
      detail = m.reason ? `(${m.reason})` : "";
    } else if (m.kind === "program") {
      detail = `step ${m.step} of ${m.steps} · ${m.label}`;
    } else {
      detail = `${Math.max(0, m.duration_s - m.elapsed_s).toFixed(1)} s to go`;
    }
    setText(this.els.detail, detail);
    const width = `${(100 * Math.min(1, Math.max(0, m.progress))).toFixed(1)}%`;
    if (this.els.fill.style.width !== width) this.els.fill.style.width = width;
    const driving = this.role === "driver";
    const { pause, stop } = this.els;
    setProperty(pause, "disabled", !driving || !live || m.state === "stopping");
    setProperty(stop, "disabled", !driving || !live);
    setText(pause, this.paused ? "Resume" : "Pause");
    const why = driving ? "" : "only the driver can pause or stop a move (STOP stops it for anyone)";
    setProperty(pause, "title", why);
    setProperty(stop, "title", why || "slow down on the path and end the move");
  }
}

// Change the page only where something changed: this runs for every state message.
function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

function setProperty(el, name, value) {
  if (el[name] !== value) el[name] = value;
}
