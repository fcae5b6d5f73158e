// The editor page's shared helpers: requests that never throw, wording, the toolbar's rules.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const { createRequest, urlFor, errorText, formatScore, clockTime, toolbarState } = require("../../app/static/js/page.js");

function answering(status, json) {
  const sent = [];
  const fetch = async (url, init) => {
    sent.push({ url, init });
    return { status, json: async () => (json instanceof Error ? Promise.reject(json) : json) };
  };
  return { fetch, sent };
}

test("a request sends JSON with the CSRF token and resolves with status and body", async () => {
  const server = answering(200, { run_id: 4 });
  const request = createRequest({ csrfToken: "tok", fetch: server.fetch });
  const answer = await request("POST", "/api/run", { source: "x", seq: 2 });
  assert.deepEqual(answer, { status: 200, body: { run_id: 4 } });
  const { url, init } = server.sent[0];
  assert.equal(url, "/api/run");
  assert.equal(init.method, "POST");
  assert.equal(init.credentials, "same-origin");
  assert.equal(init.headers["X-CSRF-Token"], "tok");
  assert.equal(init.headers["Content-Type"], "application/json");
  assert.deepEqual(JSON.parse(init.body), { source: "x", seq: 2 });
});

test("a request without a body sends no body and no content type", async () => {
  const server = answering(200, {});
  await createRequest({ csrfToken: "tok", fetch: server.fetch })("GET", "/api/state");
  assert.equal(server.sent[0].init.body, undefined);
  assert.equal(server.sent[0].init.headers["Content-Type"], undefined);
  assert.equal(server.sent[0].init.headers.Accept, "application/json");
});

test("an answer that is not JSON keeps its status with a null body", async () => {
  const request = createRequest({ csrfToken: "", fetch: answering(502, new SyntaxError("html")).fetch });
  assert.deepEqual(await request("GET", "/x"), { status: 502, body: null });
});

test("no answer at all is status 0, never a rejection", async () => {
  const request = createRequest({ csrfToken: "", fetch: async () => Promise.reject(new TypeError("offline")) });
  assert.deepEqual(await request("GET", "/x"), { status: 0, body: null });
});

test("a run's URL has its id filled in, escaped", () => {
  const urls = { events: "/api/runs/{id}/events" };
  assert.equal(urlFor(urls, "events", 12), "/api/runs/12/events");
  assert.equal(urlFor(urls, "events", "a/b"), "/api/runs/a%2Fb/events");
});

test("an error reads as the server's message with its line", () => {
  assert.equal(errorText({ message: "invalid syntax", line: 3 }), "invalid syntax (line 3)");
  assert.equal(errorText({ message: "too slow" }), "too slow");
  assert.equal(errorText({}), "The code could not run.");
});

test("scores show three significant digits, whole numbers from 1000 on", () => {
  assert.equal(formatScore(0.123456), "0.123");
  assert.equal(formatScore(12.345), "12.3");
  assert.equal(formatScore(-0.5), "-0.5");
  assert.equal(formatScore(1234.56), "1235");
  assert.equal(formatScore(NaN), "—");
  assert.equal(formatScore(null), "—");
});

test("clock times are hh:mm:ss", () => {
  assert.match(clockTime(new Date(2026, 0, 2, 9, 5, 7)), /^09:05:07$/);
});

test("the toolbar: running, paused, time up and leaving each lock what they should", () => {
  const idle = { timeUp: false, paused: false, leaving: false, runActive: false, runStarting: false, replayReady: false };
  assert.deepEqual(toolbarState(idle), { run: false, cancel: true, watch: true, submit: false });
  assert.deepEqual(toolbarState({ ...idle, runActive: true }), { run: true, cancel: false, watch: true, submit: false });
  assert.equal(toolbarState({ ...idle, runStarting: true }).run, true);
  assert.deepEqual(toolbarState({ ...idle, paused: true, replayReady: true }), { run: true, cancel: true, watch: false, submit: false });
  assert.deepEqual(toolbarState({ ...idle, timeUp: true }), { run: true, cancel: true, watch: true, submit: true });
  assert.deepEqual(toolbarState({ ...idle, leaving: true }), { run: true, cancel: true, watch: true, submit: true });
});
