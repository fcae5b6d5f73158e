// The page's boxes: an error shown at its line, the submit confirmation and the submission,
// the replay dialog. Elements, CodeMirror, the server and the player are stand-ins.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const dialogs = require("../../app/static/js/dialogs.js");
const { fakeElement, fakeDocument, fakeDialog, scriptedRequest, fakeSaver, settle } = require("./fakes.js");

const { openDialog, closeDialog, lineIndex, createCodeErrors, createSubmitDialog, createReplayDialog } = dialogs;

/** The CodeMirror calls an error at a line makes, on a document of lineCount lines. */
function fakeCodeMirror(lineCount = 10) {
  const cm = { gutter: new Map(), lineClasses: new Map(), cursor: null, scrolledTo: null, focused: false };
  cm.lineCount = () => lineCount;
  cm.getLineHandle = (index) => ({ index });
  cm.setGutterMarker = (handle, gutter, marker) => {
    assert.equal(gutter, "cm-error-gutter");
    if (marker) cm.gutter.set(handle.index, marker);
    else cm.gutter.delete(handle.index);
  };
  cm.addLineClass = (handle, where, name) => cm.lineClasses.set(handle.index, `${where}:${name}`);
  cm.removeLineClass = (handle) => cm.lineClasses.delete(handle.index);
  cm.focus = () => (cm.focused = true);
  cm.setCursor = (pos) => (cm.cursor = pos);
  cm.scrollIntoView = (pos) => (cm.scrolledTo = pos);
  return cm;
}

function codeErrorsOn(cm) {
  const box = fakeElement();
  box.hidden = true;
  return { box, errors: createCodeErrors({ editor: cm, box, document: fakeDocument() }) };
}

test("a dialog opens as a modal, or by its attribute in a browser without one", () => {
  const modal = fakeDialog();
  openDialog(modal);
  assert.equal(modal.open, true);
  closeDialog(modal);
  assert.equal(modal.open, false);
  const old = fakeDialog(false);
  openDialog(old);
  assert.equal(old.getAttribute("open"), "");
  closeDialog(old);
  assert.equal(old.getAttribute("open"), null);
});

test("a line outside the code is taken as its first or last line", () => {
  assert.deepEqual([lineIndex(1, 10), lineIndex(0, 10), lineIndex(4, 10), lineIndex(99, 10)], [0, 0, 3, 9]);
});

test("an error at a line: message under the editor, marker in the gutter, line highlighted", () => {
  const cm = fakeCodeMirror();
  const { box, errors } = codeErrorsOn(cm);
  errors.show({ message: "'(' was never closed", line: 3 });
  assert.equal(box.hidden, false);
  const link = box.firstChild;
  assert.equal(link.tagName, "BUTTON");
  assert.equal(link.textContent, "'(' was never closed (line 3)");
  assert.equal(link.title, "Go to line 3");
  assert.equal(cm.gutter.get(2).title, "'(' was never closed");
  assert.equal(cm.gutter.get(2).getAttribute("aria-label"), "error on this line");
  assert.equal(cm.lineClasses.get(2), "background:cm-error-line");
  assert.deepEqual(cm.scrolledTo, { line: 2, ch: 0 });
  assert.equal(errors.markedLine(), 3);
});

test("clicking the message puts the cursor on its line", () => {
  const cm = fakeCodeMirror();
  const { box, errors } = codeErrorsOn(cm);
  errors.show({ message: "bad", line: 7 });
  box.firstChild.dispatch("click");
  assert.equal(cm.focused, true);
  assert.deepEqual(cm.cursor, { line: 6, ch: 0 });
});

test("a new error replaces the old one, and clearing removes every trace", () => {
  const cm = fakeCodeMirror();
  const { box, errors } = codeErrorsOn(cm);
  errors.show({ message: "first", line: 2 });
  errors.show({ message: "second", line: 5 });
  assert.deepEqual([...cm.gutter.keys()], [4]);
  assert.deepEqual([...cm.lineClasses.keys()], [4]);
  assert.equal(box.textContent, "second (line 5)");
  errors.clear();
  assert.equal(cm.gutter.size, 0);
  assert.equal(cm.lineClasses.size, 0);
  assert.equal(box.hidden, true);
  assert.equal(box.textContent, "");
  assert.equal(errors.markedLine(), null);
});

test("an error without a line is only a message", () => {
  const cm = fakeCodeMirror();
  const { box, errors } = codeErrorsOn(cm);
  errors.show({ message: "too slow" });
  assert.equal(box.textContent, "too slow");
  assert.equal(box.children.length, 0);
  assert.equal(cm.gutter.size, 0);
});

test("over the plain textarea an error is a message and its link does nothing else", () => {
  const plain = { plain: true };
  const { box, errors } = codeErrorsOn(plain);
  errors.show({ message: "bad", line: 2 });
  assert.equal(box.textContent, "bad (line 2)");
  box.firstChild.dispatch("click");
  errors.clear();
  assert.equal(box.hidden, true);
});

/* ---------- Submitting ---------- */

function submitSetup({ modal = true, confirmAnswer = true, script = [] } = {}) {
  const dialog = fakeDialog(modal);
  const buttons = { cancel: fakeElement("button"), confirm: fakeElement("button"), submit: fakeElement("button"), run: fakeElement("button") };
  const saver = fakeSaver();
  const server = scriptedRequest(script);
  const ui = { notices: [], left: [], buttons: 0, asked: [] };
  const submission = createSubmitDialog({
    dialog,
    cancelButton: buttons.cancel,
    confirmButton: buttons.confirm,
    submitButton: buttons.submit,
    runButton: buttons.run,
    saver,
    getSource: () => "final code",
    request: server.request,
    url: "/api/submit",
    showNotice: (text) => ui.notices.push(text),
    leave: (url) => ui.left.push(url),
    setButtons: () => (ui.buttons += 1),
    confirm: (text) => {
      ui.asked.push(text);
      return confirmAnswer;
    },
  });
  return { dialog, buttons, saver, server, ui, submission };
}

test("Submit asks first, with the focus on keeping editing", async () => {
  const { dialog, buttons, server, submission } = submitSetup();
  await submission.ask();
  assert.equal(dialog.open, true);
  assert.equal(buttons.cancel.focused, true);
  assert.equal(server.requests.length, 0);
  buttons.cancel.dispatch("click");
  assert.equal(dialog.open, false);
  assert.equal(server.requests.length, 0);
});

test("confirming saves, submits the code with its seq and follows the server", async () => {
  const { dialog, buttons, saver, server, ui, submission } = submitSetup({ script: [{ status: 200, body: { redirect: "/s/tlx" } }] });
  await submission.ask();
  await submission.submit();
  assert.equal(dialog.open, false);
  assert.equal(buttons.submit.disabled, true);
  assert.equal(buttons.run.disabled, true);
  assert.deepEqual(ui.notices, ["Submitting…"]);
  assert.equal(saver.flushes, 1);
  assert.deepEqual(server.requests, [{ method: "POST", url: "/api/submit", body: { source: "final code", seq: 7 } }]);
  assert.equal(saver.closed, true);
  assert.equal(saver.dropped, true);
  assert.deepEqual(ui.left, ["/s/tlx"]);
});

test("the confirm button submits", async () => {
  const { buttons, server } = submitSetup();
  buttons.confirm.dispatch("click");
  await settle();
  assert.equal(server.requests.length, 1);
});

test("a session already submitted (409) goes on to the next page too", async () => {
  const { ui, submission } = submitSetup({ script: [{ status: 409, body: { redirect: "/s/tlx" } }] });
  await submission.submit();
  assert.deepEqual(ui.left, ["/s/tlx"]);
});

test("a refused submission keeps the code and says why", async () => {
  const { saver, ui, submission } = submitSetup({ script: [{ status: 0, body: null }] });
  await submission.submit();
  assert.deepEqual(ui.notices, ["Submitting…", "Not submitted: the server cannot be reached. Your code is kept; try again."]);
  assert.equal(saver.closed, false);
  assert.equal(ui.buttons, 1, "the buttons are set again");
  assert.deepEqual(ui.left, []);
});

test("without <dialog> the browser's own question is asked", async () => {
  const yes = submitSetup({ modal: false, confirmAnswer: true });
  await yes.submission.ask();
  assert.deepEqual(yes.ui.asked, ["Submit your code? You cannot change it afterwards."]);
  assert.equal(yes.server.requests.length, 1);
  const no = submitSetup({ modal: false, confirmAnswer: false });
  await no.submission.ask();
  assert.equal(no.server.requests.length, 0);
});

/* ---------- Watching a game ---------- */

function replaySetup({ script = [{ status: 200, body: { domain: "pursuit-v1", frames: [] } }], player } = {}) {
  const dialog = fakeDialog();
  const host = fakeElement();
  const closeButton = fakeElement("button");
  const watchButton = fakeElement("button");
  const server = scriptedRequest(script);
  const ui = { logs: [], buttons: 0 };
  const mounted = [];
  const defaultPlayer = {
    mount: (into, replay) => {
      const view = { replay, destroyed: false, destroy: () => (view.destroyed = true) };
      into.appendChild(fakeElement("canvas"));
      mounted.push(view);
      return view;
    },
  };
  const replays = createReplayDialog({
    dialog,
    host,
    closeButton,
    watchButton,
    request: server.request,
    urls: { replay: "/api/runs/{id}/replay" },
    log: (text, kind) => ui.logs.push({ text, kind }),
    setButtons: () => (ui.buttons += 1),
    player: player === undefined ? defaultPlayer : player,
  });
  return { dialog, host, closeButton, watchButton, server, ui, mounted, replays };
}

test("watching fetches the run's game and plays it in the dialog", async () => {
  const { dialog, host, watchButton, server, ui, mounted, replays } = replaySetup();
  const watching = replays.watch({ id: 17, number: 2 });
  assert.equal(watchButton.disabled, true, "no second click while it loads");
  await watching;
  assert.deepEqual(server.requests, [{ method: "GET", url: "/api/runs/17/replay", body: undefined }]);
  assert.equal(ui.buttons, 1);
  assert.equal(dialog.open, true);
  assert.equal(host.firstChild.tagName, "CANVAS");
  assert.equal(replays.view(), mounted[0]);
  assert.equal(mounted[0].replay.domain, "pursuit-v1");
});

test("closing stops the player and empties the dialog", async () => {
  const { dialog, host, closeButton, mounted, replays } = replaySetup();
  await replays.watch({ id: 17, number: 2 });
  closeButton.dispatch("click");
  assert.equal(mounted[0].destroyed, true);
  assert.equal(host.firstChild, null);
  assert.equal(dialog.open, false);
  assert.equal(replays.view(), null);
});

test("Esc (the dialog closing by itself) stops the player too", async () => {
  const { dialog, mounted, replays } = replaySetup();
  await replays.watch({ id: 17, number: 2 });
  dialog.close();
  assert.equal(mounted[0].destroyed, true);
  assert.equal(replays.view(), null);
});

test("no game to watch is logged with the server's reason", async () => {
  const { dialog, ui, replays } = replaySetup({ script: [{ status: 404, body: { detail: "no such run" } }] });
  await replays.watch({ id: 17, number: 2 });
  assert.deepEqual(ui.logs, [{ text: "No game to watch for run #2: no such run.", kind: "error" }]);
  assert.equal(dialog.open, false);
});

test("without the player the page says so instead of opening an empty dialog", async () => {
  const { dialog, ui, replays } = replaySetup({ player: null });
  await replays.watch({ id: 17, number: 2 });
  assert.deepEqual(ui.logs, [{ text: "The game viewer is not available on this page.", kind: "error" }]);
  assert.equal(dialog.open, false);
});

test("a game the player cannot draw is said in the dialog", async () => {
  const saved = console.error;
  console.error = () => {};
  try {
    const broken = { mount: () => { throw new Error("bad frame"); } };
    const { dialog, host, replays } = replaySetup({ player: broken });
    await replays.watch({ id: 17, number: 2 });
    assert.equal(dialog.open, true);
    assert.equal(host.textContent, "This game could not be shown.");
  } finally {
    console.error = saved;
  }
});

test("nothing finished yet, nothing to watch", async () => {
  const { server, replays } = replaySetup();
  await replays.watch(null);
  assert.equal(server.requests.length, 0);
});
