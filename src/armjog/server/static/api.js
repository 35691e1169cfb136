// The HTTP side of the arm: previews and move starts (POST, JSON in and out).
//
// Requests that move the arm carry this page's socket key (sent by the server in the
// "client_key" message), so the server knows they come from the driver. Every answer
// is an object with `ok`; a refusal has `error` (and for programs `problems`), and
// `status` is the HTTP status.

export class Api {
  constructor() {
    this.key = null;
    this.header = "x-armjog-client";
  }

  setKey({ key, header }) {
    this.key = key;
    if (header) this.header = header;
  }

  async post(path, body, { driver = false } = {}) {
    const headers = { "content-type": "application/json" };
    if (driver && this.key) headers[this.header] = this.key;
    let response;
    try {
      response = await fetch(path, {
        method: "POST",
        headers,
        body: JSON.stringify(body),
        cache: "no-store",
      });
    } catch (error) {
      return { ok: false, status: 0, error: `no answer from the arm (${error.message})` };
    }
    const text = await response.text();
    let data;
    try {
      data = JSON.parse(text);
    } catch {
      data = { ok: false, error: text.trim() || `${response.status} ${response.statusText}` };
    }
    if (typeof data !== "object" || data === null) data = { ok: false, error: "a malformed answer" };
    return { ...data, status: response.status };
  }
}
