// Autosave timing and failure handling, with a fake clock and a fake server.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const { createSaver, recoverLocalCopy } = require("../../app/static/js/saver.js");
const { fakeClock } = require("./fakes.js");

function memoryStorage() {
  const items = new Map();
  return {
    getItem: (k) => (items.has(k) ? items.get(k) : null),
    setItem: (k, v) => items.set(k, String(v)),
    removeItem: (k) => items.delete(k),
    items,
  };
}

/** A server answering each save with the next scripted status (200 when the script is done). */
function fakeServer(clock, script = []) {
  const saves = [];
  const fetch = async (url, init) => {
    const body = JSON.parse(init.body);
    saves.push({ at: clock.now(), ...body });
    const status = script.length ? script.shift() : 200;
    if (status === 0) throw new TypeError("network down");
    const answers = {
      200: { seq: body.seq, saved_at: "2026-12-14T02:00:00Z", sha256: "x" },
      409: { detail: "submitted", redirect: "/s/tlx" },
      413: { detail: "Your code is over 64 KB." },
      429: { detail: "Saving too often.", retry_after: 3 },
      500: { detail: "oops" },
    };
    return { status, json: async () => answers[status] };
  };
  return { fetch, saves };
}

function setup(script) {
  const clock = fakeClock();
  const server = fakeServer(clock, script);
  const storage = memoryStorage();
  const doc = { text: "def f(): pass\n" };
  const states = [];
  const redirects = [];
  const saver = createSaver({
    url: "/api/editor/save",
    csrfToken: "t",
    storageKey: "k",
    initialSeq: 5,
    savedSource: doc.text,
    getSource: () => doc.text,
    onState: (s) => states.push(s),
    onRedirect: (u) => redirects.push(u),
    fetch: server.fetch,
    now: clock.now,
    setTimeout: clock.setTimeout,
    clearTimeout: clock.clearTimeout,
    storage,
  });
  const type = (extra) => {
    doc.text += extra;
    saver.changed();
  };
  return { clock, server, storage, doc, states, redirects, saver, type };
}

test("a pause in typing saves after the debounce, with the next seq", async () => {
  const { clock, server, saver, type } = setup();
  type("x");
  await clock.advance(799);
  assert.equal(server.saves.length, 0);
  await clock.advance(1);
  assert.equal(server.saves.length, 1);
  assert.equal(server.saves[0].seq, 6);
  assert.equal(saver.state().state, "saved");
  assert.equal(saver.hasUnsaved(), false);
});

test("continuous typing is saved within 2 s of the first keystroke", async () => {
  const { clock, server, type } = setup();
  for (let i = 0; i < 30; i++) {
    type("a");
    await clock.advance(200);
  }
  assert.ok(server.saves.length >= 2, "saved while typing");
  assert.ok(server.saves[0].at <= 2000);
  const seqs = server.saves.map((s) => s.seq);
  assert.deepEqual(seqs, [...seqs].sort((a, b) => a - b));
});

test("a failing network is retried with growing delays and the copy stays local", async () => {
  const { clock, server, storage, saver, type, doc } = setup([0, 500, 0]);
  type("y");
  await clock.advance(800);
  assert.equal(saver.state().state, "offline");
  assert.equal(JSON.parse(storage.getItem("k")).source, doc.text);
  await clock.advance(1000);
  assert.equal(server.saves.length, 2);
  await clock.advance(1999);
  assert.equal(server.saves.length, 2);
  await clock.advance(1);
  assert.equal(server.saves.length, 3);
  await clock.advance(4000);
  assert.equal(server.saves.length, 4);
  assert.equal(saver.state().state, "saved");
  assert.equal(storage.getItem("k"), null);
});

test("413 shows the server's message and waits for the next change", async () => {
  const { clock, server, saver, type } = setup([413]);
  type("big");
  await clock.advance(800);
  assert.equal(saver.state().state, "error");
  assert.equal(saver.state().message, "Your code is over 64 KB.");
  await clock.advance(20000);
  assert.equal(server.saves.length, 1);
  type("!");
  await clock.advance(800);
  assert.equal(server.saves.length, 2);
});

test("409 stops saving and follows the redirect", async () => {
  const { clock, saver, redirects, type } = setup([409]);
  type("z");
  await clock.advance(800);
  assert.deepEqual(redirects, ["/s/tlx"]);
  assert.equal(saver.hasUnsaved(), false);
});

test("flush saves at once, without waiting for the debounce", async () => {
  const { server, saver, type } = setup();
  type("q");
  const outcome = await saver.flush();
  assert.equal(outcome.ok, true);
  assert.equal(server.saves.length, 1);
  assert.equal(outcome.seq, 6);
});

test("a local copy is restored only when the server does not have it", () => {
  const storage = memoryStorage();
  storage.setItem("k", JSON.stringify({ source: "mine", seq: 9 }));
  assert.equal(recoverLocalCopy(storage, "k", "server", 9).source, "mine");
  assert.equal(recoverLocalCopy(storage, "k", "server", 10), null);
  assert.equal(storage.getItem("k"), null);
});

test("429 waits the time the server asks, then saves", async () => {
  const { clock, server, saver, type } = setup([429]);
  type("w");
  await clock.advance(800);
  assert.equal(saver.state().state, "pending");
  await clock.advance(2999);
  assert.equal(server.saves.length, 1);
  await clock.advance(1);
  assert.equal(server.saves.length, 2);
  assert.equal(saver.state().state, "saved");
});

/** A server holding another tab's save at seq 20: it keeps a save only above the last seq. */
function otherTabServer(storedSeq, keptFlag = true) {
  const saves = [];
  let stored = storedSeq;
  const fetch = async (url, init) => {
    const body = JSON.parse(init.body);
    saves.push(body.seq);
    const kept = body.seq > stored;
    stored = Math.max(stored, body.seq);
    const answer = { seq: stored, saved_at: "2026-12-14T02:00:00Z" };
    if (keptFlag) answer.kept = kept;
    return { status: 200, json: async () => answer };
  };
  return { fetch, saves };
}

function otherTabSetup(server, initialSeq) {
  const clock = fakeClock();
  const storage = memoryStorage();
  const doc = { text: "a" };
  const saver = createSaver({
    url: "/s", csrfToken: "t", storageKey: "k", initialSeq, savedSource: "a",
    getSource: () => doc.text, fetch: server.fetch, now: clock.now, setTimeout: clock.setTimeout,
    clearTimeout: clock.clearTimeout, storage,
  });
  return { clock, storage, doc, saver };
}

test("a save the server did not keep (a later seq exists) says so, keeps the local copy and is not resent on its own", async () => {
  const server = otherTabServer(20, false);
  const { clock, storage, doc, saver } = otherTabSetup(server, 3);
  doc.text = "ab";
  saver.changed();
  await clock.advance(10000);
  assert.deepEqual(server.saves, [4], "the other tab's newer code is not overwritten behind its back");
  assert.equal(saver.state().state, "conflict");
  assert.match(saver.state().message, /another tab/);
  assert.equal(JSON.parse(storage.getItem("k")).source, "ab", "this page's text is kept in the browser");
  assert.equal(saver.hasUnsaved(), true);
  doc.text = "abc";
  saver.changed();
  await clock.advance(3000);
  assert.deepEqual(server.saves, [4, 21], "the participant's next edit here is saved above the other tab's");
  assert.equal(saver.state().state, "saved");
});

test("a second tab's save at the same seq that the server did not keep is not shown as saved", async () => {
  const server = otherTabServer(6);
  const { clock, storage, doc, saver } = otherTabSetup(server, 5);
  doc.text = "mine";
  saver.changed();
  await clock.advance(3000);
  assert.deepEqual(server.saves, [6]);
  assert.equal(saver.state().state, "conflict", "kept: false is the truth, whatever the seq");
  assert.equal(JSON.parse(storage.getItem("k")).source, "mine");
  const flushed = await saver.flush();
  assert.equal(flushed.ok, true, "a run's flush saves this text above the other tab's");
  assert.deepEqual(server.saves, [6, 7]);
});
