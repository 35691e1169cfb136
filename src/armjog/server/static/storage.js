// What the page keeps in this browser across reloads: the Teach keyframes and the
// Program editor's text, in localStorage, under a key per arm (its name and geometry),
// so another arm served from the same address starts empty.
//
// Stored values are JSON objects with a version `v`; anything unreadable, of another
// version or malformed is ignored (left as it is: a newer page may own it). Storage
// that is missing or refuses a write (private mode, full, blocked) makes saving a
// no-op after one call of `onError`; the page works as before, it only forgets.

const PREFIX = "armjog:";
export const VERSION = 1;

/** The part of the key that names the arm: its name, link lengths, elbow and joints. */
export function armKey(info) {
  const arm = info.arm || {};
  const joints = Object.keys(arm.joints || {}).sort();
  return JSON.stringify([info.server && info.server.arm_name, arm.l1, arm.l2, arm.elbow, joints]);
}

function openStorage() {
  try {
    const storage = window.localStorage; // a getter that throws where storage is blocked
    if (!storage) return null;
    storage.getItem(`${PREFIX}probe`);
    return storage;
  } catch {
    return null;
  }
}

/** One stored value (`what`: "teach", "program") for one arm. */
export class Saved {
  constructor(storage, key, onError) {
    this.storage = storage;
    this.key = key;
    this.onError = onError;
  }

  /** The stored object of this version, or null (none, unreadable or another version). */
  load() {
    if (!this.storage) return null;
    try {
      const raw = this.storage.getItem(this.key);
      if (raw === null) return null;
      const data = JSON.parse(raw);
      if (data === null || typeof data !== "object" || Array.isArray(data)) return null;
      return data.v === VERSION ? data : null;
    } catch {
      return null;
    }
  }

  /** Store `data` (an object; `v` is added); false if the browser would not. */
  save(data) {
    if (!this.storage) {
      this.onError(null);
      return false;
    }
    try {
      this.storage.setItem(this.key, JSON.stringify({ ...data, v: VERSION }));
      return true;
    } catch (error) {
      this.clear(); // what is there is older than the page: better nothing than that
      this.onError(error);
      return false;
    }
  }

  clear() {
    if (!this.storage) return;
    try {
      this.storage.removeItem(this.key);
    } catch {
      // nothing kept, nothing to do
    }
  }
}

/** The page's stored values for the arm `info` describes: {teach, program}. */
export function openSaved(info, { onError = () => {} } = {}) {
  const storage = openStorage();
  let told = false;
  const once = (error) => {
    if (told) return;
    told = true;
    onError(error);
  };
  const arm = armKey(info);
  return {
    teach: new Saved(storage, `${PREFIX}teach:${arm}`, once),
    program: new Saved(storage, `${PREFIX}program:${arm}`, once),
  };
}
