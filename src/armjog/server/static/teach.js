// Teach: mark keyframes while jogging (the Mark button or M), each the tip's position
// then (x, y; on a spatial arm x, y, z, and the tool's pitch where it is on a wrist),
// with an optional gripper action and wait; list them (drawn on the workspace as
// dots), and turn them into a program (POST /api/program/from_keyframes): saved as a
// .toml file, or put in the program editor to check and run. The list and the name are
// kept in this browser (`saved`, see storage.js) and come back on a reload.

import { saveFile } from "./program.js";

const mm = (v) => (v * 1000).toFixed(1);

export class Teach {
  constructor(api, view, els, options) {
    const { tip, speed, hasGripper, reach, toast, onProgram, saved = null } = options;
    const { spatial = false, pitch = null } = options;
    // the server's limits (/api/state's server block), not copies of them
    const { maxKeyframes, maxWaitS, maxNameChars } = options;
    this.api = api;
    this.view = view;
    this.els = els; // {mark, gripper, gripperRow, wait, list, count, clear, name, save, edit}
    this.tip = tip; // () => {x, y} (and z on a spatial arm) or null
    this.spatial = spatial; // keyframes have z
    this.pitch = pitch; // () => the tool's pitch now, deg (an arm with a wrist), or null
    this.speed = speed; // () => m/s for the program
    this.maxKeyframes = maxKeyframes;
    this.maxWaitS = maxWaitS; // longest wait at a keyframe, s
    this.maxNameChars = maxNameChars; // longest program name, characters
    els.wait.max = String(maxWaitS);
    els.name.maxLength = maxNameChars;
    this.toast = toast;
    this.onProgram = onProgram; // (text, filename) => put it in the editor
    this.hasGripper = hasGripper;
    this.reach = reach; // m: stored keyframes farther out than a few reaches are not this arm's
    this.saved = saved; // {load, save, clear} or null
    this.keyframes = [];
    this.restoring = true; // renders that show what is stored need not store it again
    els.gripperRow.hidden = !hasGripper;
    els.mark.addEventListener("click", () => this.mark());
    els.clear.addEventListener("click", () => this.clear());
    els.save.addEventListener("click", () => this.save());
    els.edit.addEventListener("click", () => this.toEditor());
    els.name.addEventListener("input", () => this.persist());
    els.list.addEventListener("click", (event) => {
      const button = event.target.closest("button[data-index]");
      if (button) this.remove(Number(button.dataset.index));
    });
    this.render();
    this.restoring = false;
  }

  /** Take back the keyframes and name kept from before the reload, if they are valid;
   * the number of keyframes restored. */
  restore() {
    const data = this.saved ? this.saved.load() : null;
    const keyframes = data ? this.validKeyframes(data.keyframes) : null;
    if (!keyframes || keyframes.length === 0) return 0;
    this.keyframes = keyframes;
    const name = data.name;
    if (typeof name === "string" && name.trim() && name.length <= this.maxNameChars) {
      this.els.name.value = name;
    }
    this.restoring = true;
    this.render();
    this.restoring = false;
    return keyframes.length;
  }

  /** `list` as keyframes if every one is sound for this arm, else null. */
  validKeyframes(list) {
    if (!Array.isArray(list) || list.length > this.maxKeyframes) return null;
    const far = 10 * this.reach;
    const out = [];
    for (const k of list) {
      if (k === null || typeof k !== "object") return null;
      const { x, y, z, pitch_deg: pitch, gripper, wait_s: wait } = k;
      const sound = (v) => typeof v === "number" && Number.isFinite(v) && Math.abs(v) <= far;
      if (!sound(x) || !sound(y)) return null;
      const keyframe = { x, y };
      // A spatial arm's keyframes are in space; another arm's (or a planar one's) are not this arm's.
      if (this.spatial !== (z !== undefined) || (pitch !== undefined && !this.pitch)) return null;
      if (this.spatial) {
        if (!sound(z)) return null;
        keyframe.z = z;
      }
      if (pitch !== undefined) {
        if (typeof pitch !== "number" || !(Math.abs(pitch) <= 360)) return null;
        keyframe.pitch_deg = pitch;
      }
      if (gripper !== undefined) {
        if (!this.hasGripper || (gripper !== "open" && gripper !== "close")) return null;
        keyframe.gripper = gripper;
      }
      if (wait !== undefined) {
        if (typeof wait !== "number" || !(wait > 0 && wait <= this.maxWaitS)) return null;
        keyframe.wait_s = wait;
      }
      out.push(keyframe);
    }
    return out;
  }

  /** Keep the list in this browser; an empty list forgets it. */
  persist() {
    if (!this.saved || this.restoring) return;
    if (this.keyframes.length === 0) this.saved.clear();
    else this.saved.save({ keyframes: this.keyframes, name: this.els.name.value });
  }

  /** Mark where the tip is now. */
  mark() {
    const tip = this.tip();
    if (tip === null) return false;
    if (this.keyframes.length >= this.maxKeyframes) {
      this.toast(`at most ${this.maxKeyframes} keyframes; save these and start again`, "error");
      return false;
    }
    const keyframe = { x: round(tip.x), y: round(tip.y) };
    if (this.spatial) keyframe.z = round(tip.z);
    const pitch = this.pitch ? this.pitch() : null;
    if (pitch !== null && Number.isFinite(pitch)) keyframe.pitch_deg = Math.round(pitch * 100) / 100;
    const gripper = this.els.gripperRow.hidden ? "" : this.els.gripper.value;
    if (gripper) keyframe.gripper = gripper;
    const wait = Number(this.els.wait.value);
    if (this.els.wait.value !== "" && Number.isFinite(wait) && wait > 0) {
      if (wait > this.maxWaitS) {
        this.toast(`a wait is at most ${this.maxWaitS} s`, "error");
        return false;
      }
      keyframe.wait_s = wait;
    }
    this.keyframes.push(keyframe);
    // The gripper action and the wait belong to this mark only.
    this.els.wait.value = "";
    this.els.gripper.value = "";
    this.render();
    const list = this.els.list;
    list.scrollTop = list.scrollHeight;
    return true;
  }

  remove(index) {
    this.keyframes.splice(index, 1);
    this.render();
  }

  clear() {
    this.keyframes = [];
    this.render();
  }

  render() {
    const { list, count, save, edit, clear } = this.els;
    list.replaceChildren(
      ...this.keyframes.map((k, i) => {
        const li = document.createElement("li");
        const xyz = k.z === undefined ? [k.x, k.y] : [k.x, k.y, k.z];
        const what = [`(${xyz.map(mm).join(", ")}) mm`];
        if (k.pitch_deg !== undefined) what.push(`pitch ${k.pitch_deg.toFixed(1)}°`);
        if (k.gripper) what.push(`gripper ${k.gripper}`);
        if (k.wait_s) what.push(`wait ${k.wait_s} s`);
        const text = document.createElement("span");
        text.textContent = what.join(" · ");
        const remove = document.createElement("button");
        remove.type = "button";
        remove.className = "btn-icon";
        remove.dataset.index = String(i);
        remove.title = `remove keyframe ${i + 1}`;
        remove.setAttribute("aria-label", remove.title);
        remove.textContent = "×";
        li.append(text, remove);
        return li;
      }),
    );
    const n = this.keyframes.length;
    count.textContent = n ? `${n} keyframe${n === 1 ? "" : "s"}` : "no keyframes yet";
    save.disabled = edit.disabled = clear.disabled = n === 0;
    const points = this.keyframes.map((k) => (k.z === undefined ? [k.x, k.y] : [k.x, k.y, k.z]));
    this.view.setOverlay("marks", n ? { points, dots: points } : null);
    this.persist();
  }

  /** The program through the keyframes, from the server: {ok, text, filename} or an error. */
  async build() {
    const name = this.els.name.value.trim() || "keyframes";
    const answer = await this.api.post("/api/program/from_keyframes", {
      keyframes: this.keyframes,
      name,
      speed_mps: this.speed(),
    });
    if (!answer.ok) this.toast(`Cannot write the program: ${answer.error}`, "error");
    return answer;
  }

  async save() {
    const answer = await this.build();
    if (answer.ok) saveFile(answer.filename, answer.text);
    return answer;
  }

  async toEditor() {
    const answer = await this.build();
    if (answer.ok) this.onProgram(answer.text, answer.filename);
    return answer;
  }
}

/** Metres to 0.1 mm, as the server rounds paths. */
function round(v) {
  return Math.round(v * 10000) / 10000;
}
