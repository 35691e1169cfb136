// The program editor: a program's TOML typed, pasted or opened from a file, checked by
// the server as you type (POST /api/program/preview, from where the arm is now), its
// path drawn on the workspace, its steps listed, and every problem shown with its line
// and key (click one to go to its line). Run starts it (POST /api/program/start,
// driver only); the move bar then shows its progress, Pause and Stop. The text is kept
// in this browser (`saved`, see storage.js) and comes back on a reload; emptying the
// editor forgets it.

/** Wait this long after the last keystroke before asking for a preview, ms. */
const PREVIEW_DELAY_MS = 350;

/** The tip must have moved this far from where a preview was planned to redo it, m. */
const REPLAN_M = 0.002;

const encoder = new TextEncoder();

export function formatDuration(seconds) {
  if (!Number.isFinite(seconds)) return "—";
  if (seconds < 60) return `${seconds.toFixed(1)} s`;
  const m = Math.floor(seconds / 60);
  return `${m} min ${Math.round(seconds - 60 * m)} s`;
}

export class ProgramEditor {
  constructor(api, view, els, { maxBytes, maxNameChars, tip, onChange, toast, saved = null }) {
    this.api = api;
    this.view = view;
    this.els = els; // {text, file, open, save, run, summary, problems, steps}
    this.maxBytes = maxBytes;
    this.maxNameChars = maxNameChars; // longest file name kept with the text (the server's)
    this.tip = tip; // () => {x, y} or null
    this.onChange = onChange;
    this.toast = toast;
    this.source = "program";
    this.preview = null; // the latest answer for the text as it is
    this.previewTip = null;
    this.seq = 0;
    this.timer = null;
    this.starting = false;
    this.saved = saved; // {load, save, clear} or null
    this.pathHidden = false; // a program ran: its planned path is not drawn again by itself
    els.text.addEventListener("input", () => {
      this.pathHidden = false;
      this.persist();
      this.schedulePreview();
    });
    els.open.addEventListener("click", () => els.file.click());
    els.file.addEventListener("change", () => this.openFile());
    els.save.addEventListener("click", () => this.download());
    els.problems.addEventListener("click", (event) => this.jumpFrom(event));
    els.steps.addEventListener("click", (event) => this.jumpFrom(event));
  }

  get text() {
    return this.els.text.value;
  }

  /** Put a program in the editor (from a file, or from the keyframes) and check it. */
  setText(text, source = "program") {
    this.pathHidden = false;
    this.els.text.value = text;
    this.source = source;
    this.persist();
    this.previewNow();
  }

  /** Take back the text kept from before the reload, if any, and check it; whether
   * there was one. */
  restore() {
    const data = this.saved ? this.saved.load() : null;
    const text = data ? data.text : null;
    // Text over the size limit comes back (to be shown refused), up to what no page writes.
    if (typeof text !== "string" || text === "" || text.length > 4 * this.maxBytes) return false;
    const source = data.source;
    const usable =
      typeof source === "string" &&
      source.length > 0 &&
      source.length <= this.maxNameChars &&
      !/[\x00-\x1f]/.test(source);
    this.els.text.value = text;
    this.source = usable ? source : "program";
    this.previewNow();
    return true;
  }

  /** Keep the text in this browser; an empty editor forgets it. */
  persist() {
    if (!this.saved) return;
    if (this.text === "") this.saved.clear();
    else this.saved.save({ text: this.text, source: this.source });
  }

  async openFile() {
    const file = this.els.file.files[0];
    this.els.file.value = "";
    if (!file) return;
    if (file.size > this.maxBytes) {
      this.toast(`${file.name} is ${file.size} bytes; a program may have ${this.maxBytes}`, "error");
      return;
    }
    this.setText(await file.text(), file.name);
  }

  download() {
    const name = /\.toml$/i.test(this.source) ? this.source : `${this.source}.program.toml`;
    saveFile(name, this.text);
  }

  schedulePreview() {
    clearTimeout(this.timer);
    this.seq += 1; // an answer on its way is for older text
    this.preview = null;
    this.onChange();
    this.timer = setTimeout(() => this.previewNow(), PREVIEW_DELAY_MS);
  }

  /** Ask the server to check the text and plan it from where the arm is. */
  async previewNow() {
    clearTimeout(this.timer);
    const seq = ++this.seq;
    const text = this.text;
    this.preview = null;
    if (text.trim() === "") {
      this.show(null);
      return;
    }
    const size = encoder.encode(text).length;
    if (size > this.maxBytes) {
      const message = `the program is ${size} bytes; the limit is ${this.maxBytes} bytes`;
      this.show({ ok: false, error: message, problems: [{ line: 0, key: "", message }] });
      return;
    }
    this.els.summary.textContent = "checking…";
    this.onChange(); // Run waits for the check
    const tip = this.tip();
    const answer = await this.api.post("/api/program/preview", { text, source: this.source });
    if (seq !== this.seq) return;
    this.previewTip = tip;
    this.show(answer);
  }

  /** The arm rests somewhere else than where the preview was planned from. */
  tipMoved(tip) {
    const from = this.previewTip;
    if (!this.preview || !from) return; // none yet, or one on its way
    if (Math.hypot(tip.x - from.x, tip.y - from.y) > REPLAN_M) this.previewNow();
  }

  show(answer) {
    this.preview = answer;
    const { summary, problems, steps } = this.els;
    problems.replaceChildren();
    steps.replaceChildren();
    if (answer === null) {
      summary.textContent = "Type or open a program (TOML): its path is drawn before it runs.";
      summary.dataset.kind = "";
      this.view.setOverlay("program", null);
    } else if (answer.ok) {
      const name = answer.name || this.source;
      summary.textContent =
        `${name} · ${answer.steps.length} step${answer.steps.length === 1 ? "" : "s"} · ` +
        `${formatDuration(answer.duration_s)}`;
      summary.dataset.kind = "ok";
      for (const step of answer.steps) {
        steps.append(item(step.line, step.label, formatDuration(step.duration_s)));
      }
      for (const note of answer.notes || []) problems.append(item(0, "note", note, "note"));
      const dots = answer.steps.map((s) => s.end || s.at).filter(Boolean);
      this.view.setOverlay("program", this.pathHidden ? null : { points: answer.path, dots });
    } else {
      const list = answer.problems && answer.problems.length ? answer.problems : [{ line: 0, key: "", message: answer.error }];
      summary.textContent = list.length === 1 ? "1 problem:" : `${list.length} problems:`;
      summary.dataset.kind = "refused";
      for (const p of list) problems.append(item(p.line, p.key, p.message, "problem"));
      this.view.setOverlay("program", null);
    }
    this.onChange();
  }

  /** A program's move ended: its path is old now; drawn again once the text changes. */
  ran() {
    this.pathHidden = true;
    this.view.setOverlay("program", null);
  }

  get ready() {
    return Boolean(this.preview && this.preview.ok) && !this.starting;
  }

  async run() {
    if (!this.ready) return null;
    this.starting = true;
    this.onChange();
    const answer = await this.api.post(
      "/api/program/start",
      { text: this.text, source: this.source },
      { driver: true },
    );
    this.starting = false;
    if (!answer.ok) {
      if (answer.problems) this.show(answer);
      this.toast(`The program did not start: ${answer.error}`, "error");
    }
    this.onChange();
    return answer;
  }

  jumpFrom(event) {
    const li = event.target.closest("li[data-line]");
    if (!li) return;
    const line = Number(li.dataset.line);
    if (line > 0) this.selectLine(line);
  }

  /** Select line `line` (1-based) of the text and scroll to it. */
  selectLine(line) {
    const el = this.els.text;
    const lines = el.value.split("\n");
    const n = Math.min(line, lines.length);
    let start = 0;
    for (let i = 0; i < n - 1; i += 1) start += lines[i].length + 1;
    el.focus();
    el.setSelectionRange(start, start + lines[n - 1].length);
    const lineHeight = parseFloat(getComputedStyle(el).lineHeight) || 18;
    el.scrollTop = Math.max(0, (n - 3) * lineHeight);
  }
}

function item(line, key, message, kind = "step") {
  const li = document.createElement("li");
  li.className = kind;
  if (line > 0) {
    li.dataset.line = String(line);
    li.title = `go to line ${line}`;
  }
  const where = document.createElement("span");
  where.className = "where";
  where.textContent = line > 0 ? `line ${line}` : "";
  const what = document.createElement("span");
  what.className = "what";
  what.textContent = key ? (kind === "step" ? key : `${key}: `) : "";
  const text = document.createElement("span");
  text.className = "text";
  text.textContent = message;
  li.append(where, what, text);
  return li;
}

/** Offer `text` as a file download named `name`. */
export function saveFile(name, text) {
  const url = URL.createObjectURL(new Blob([text], { type: "application/toml" }));
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
