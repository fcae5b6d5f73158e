/* Autosave of the participant's code to the server.

   Nothing typed may be lost: every change is copied to localStorage at once (a closed tab or
   a crashed browser keeps it), and sent to the server shortly after typing stops, or at the
   latest MAX_WAIT_MS after the first unsaved keystroke, so continuous typing is saved too.
   Each save carries a sequence number larger than the last one, so the server can drop a
   save that arrives late. */
(function (root) {
  "use strict";

  const DEBOUNCE_MS = 800;
  const MAX_WAIT_MS = 2000;
  const BACKOFF_MS = [1000, 2000, 4000, 8000, 15000];
  const CONFLICT_MESSAGE =
    "another tab or computer saved newer code for this session; this page's text is kept in this " +
    "browser. Reload to see the saved code, or type here to save this text over it";

  /** The local copy's storage, or null where the browser refuses it (private modes). */
  function defaultStorage() {
    try {
      const storage = root.localStorage;
      const probe = "sasslab.probe";
      storage.setItem(probe, "1");
      storage.removeItem(probe);
      return storage;
    } catch (err) {
      return null;
    }
  }

  /** Read the local copy ({source, seq}) kept under key, or null. */
  function readLocalCopy(storage, key) {
    if (!storage) return null;
    try {
      const copy = JSON.parse(storage.getItem(key) || "null");
      if (copy && typeof copy.source === "string" && Number.isInteger(copy.seq)) return copy;
    } catch (err) {
      // A damaged copy is worth less than the server's; ignore it.
    }
    return null;
  }

  /** The local copy to restore over the server's code, or null when the server's is newer.
      A copy exists only while its text was not confirmed saved; its seq is the last number
      this browser used, so a server seq above it means a later save from elsewhere. */
  function recoverLocalCopy(storage, key, serverSource, serverSeq) {
    const copy = readLocalCopy(storage, key);
    if (!copy) return null;
    if (copy.seq >= serverSeq && copy.source !== serverSource) return copy;
    try {
      storage.removeItem(key);
    } catch (err) {
      // Nothing to do: the copy is simply stale.
    }
    return null;
  }

  /**
   * Create an autosaver.
   * options: url, csrfToken, storageKey, initialSeq, savedSource (what the server holds),
   *   getSource() -> str, onState({state, savedAt, message}), onRedirect(url);
   *   for tests: fetch, now, setTimeout, clearTimeout, storage.
   * States: "saved", "pending" (typed, save due soon), "saving", "offline" (retrying),
   *   "error" (not saved; message says why; waits for the next change), "conflict" (the server
   *   kept another tab's code, not this one; waits for the next change), "closed".
   */
  function createSaver(options) {
    const fetchFn = options.fetch || root.fetch.bind(root);
    const now = options.now || Date.now;
    const setTimer = options.setTimeout || root.setTimeout.bind(root);
    const clearTimer = options.clearTimeout || root.clearTimeout.bind(root);
    const storage = options.storage === undefined ? defaultStorage() : options.storage;
    const key = options.storageKey;

    let seq = options.initialSeq || 0;
    let savedSource = options.savedSource;
    let savedAt = null;
    let firstUnsavedAt = null;
    let debounceTimer = null;
    let retryTimer = null;
    let failures = 0;
    let inFlight = null;
    let blocked = false; // an answer that retrying cannot change (413, 403, ...)
    let closed = false;
    let state = { state: "saved", savedAt: null, message: "" };

    function setState(name, message) {
      state = { state: name, savedAt: savedAt, message: message || "" };
      if (options.onState) options.onState(state);
    }

    function hasUnsaved() {
      return options.getSource() !== savedSource;
    }

    function keepLocalCopy() {
      if (!storage) return;
      try {
        storage.setItem(key, JSON.stringify({ source: options.getSource(), seq: seq, at: now() }));
      } catch (err) {
        // Storage full: the server copy is then the only one; nothing else to do here.
      }
    }

    function dropLocalCopy() {
      if (!storage) return;
      try {
        storage.removeItem(key);
      } catch (err) {
        // Ignored: a leftover copy is discarded at the next load (its seq is old).
      }
    }

    /** Called on every edit: keep the text locally, then schedule a save. */
    function changed() {
      if (closed) return;
      keepLocalCopy();
      blocked = false;
      if (firstUnsavedAt === null) firstUnsavedAt = now();
      if (state.state === "saved" || state.state === "error" || state.state === "conflict") setState("pending");
      schedule();
    }

    /** Save after a pause in typing, but never later than MAX_WAIT_MS after the first change. */
    function schedule() {
      if (closed || blocked || inFlight || retryTimer) return;
      if (debounceTimer) clearTimer(debounceTimer);
      const t = now();
      const due = Math.min(t + DEBOUNCE_MS, firstUnsavedAt + MAX_WAIT_MS);
      debounceTimer = setTimer(function () {
        debounceTimer = null;
        saveNow();
      }, Math.max(0, due - t));
    }

    function cancelTimers() {
      if (debounceTimer) clearTimer(debounceTimer);
      if (retryTimer) clearTimer(retryTimer);
      debounceTimer = null;
      retryTimer = null;
    }

    /** Send the current text now; resolves with the outcome of that save. */
    function saveNow() {
      if (inFlight) return inFlight;
      cancelTimers();
      if (closed) return Promise.resolve(outcome());
      if (!hasUnsaved()) {
        firstUnsavedAt = null;
        if (state.state !== "error" && state.state !== "conflict") setState("saved");
        return Promise.resolve(outcome());
      }
      const source = options.getSource();
      seq += 1;
      const sentSeq = seq;
      firstUnsavedAt = null;
      keepLocalCopy();
      setState("saving");
      inFlight = post(source, sentSeq)
        .then(function (answer) {
          handleAnswer(answer, source, sentSeq);
        })
        .then(function () {
          inFlight = null;
          afterSave();
          return outcome();
        });
      return inFlight;
    }

    function post(source, sentSeq) {
      return fetchFn(options.url, {
        method: "POST",
        credentials: "same-origin",
        headers: { "Content-Type": "application/json", "X-CSRF-Token": options.csrfToken },
        body: JSON.stringify({ source: source, seq: sentSeq }),
      }).then(
        function (response) {
          return response.json().then(
            function (body) {
              return { status: response.status, body: body };
            },
            function () {
              return { status: response.status, body: null };
            }
          );
        },
        function () {
          return { status: 0, body: null }; // the network, not the server
        }
      );
    }

    function handleAnswer(answer, source, sentSeq) {
      const body = answer.body || {};
      if (answer.status === 200) {
        failures = 0;
        if (body.kept === false || (Number.isInteger(body.seq) && body.seq > sentSeq)) {
          // Another tab or machine saved later (or at the same number): the server kept its
          // code, not ours. Say so, keep ours in this browser, and do not overwrite theirs on
          // our own: the participant's next edit here (or a run) saves ours above it.
          if (Number.isInteger(body.seq) && body.seq > seq) seq = body.seq;
          blocked = true;
          keepLocalCopy();
          setState("conflict", CONFLICT_MESSAGE);
          return;
        }
        savedSource = source;
        savedAt = body.saved_at || new Date(now()).toISOString();
        if (hasUnsaved()) {
          keepLocalCopy();
        } else {
          dropLocalCopy();
        }
        setState(hasUnsaved() ? "pending" : "saved");
        return;
      }
      if (answer.status === 409) {
        close();
        dropLocalCopy(); // the session is over; its code is the server's now
        if (options.onRedirect && body.redirect) options.onRedirect(body.redirect);
        return;
      }
      if (answer.status === 0 || answer.status >= 500) {
        failures += 1;
        retryIn(BACKOFF_MS[Math.min(failures, BACKOFF_MS.length) - 1], "offline");
        return;
      }
      if (answer.status === 429) {
        // Saving too often: the text is fine, only the moment is wrong; try again later.
        const wait = Number(body.retry_after) > 0 ? Number(body.retry_after) * 1000 : BACKOFF_MS[1];
        retryIn(Math.min(wait, BACKOFF_MS[BACKOFF_MS.length - 1]), "pending");
        return;
      }
      // 413 (too large), 403 (a stale page) and the like: retrying the same text is useless.
      blocked = true;
      setState("error", detailOf(answer));
    }

    function retryIn(delay, stateName) {
      setState(stateName);
      retryTimer = setTimer(function () {
        retryTimer = null;
        saveNow();
      }, delay);
    }

    function afterSave() {
      if (closed || blocked || retryTimer || !hasUnsaved()) return;
      if (firstUnsavedAt === null) firstUnsavedAt = now();
      schedule();
    }

    function outcome() {
      return { ok: !closed && state.state === "saved", state: state.state, seq: seq, message: state.message };
    }

    /** Save whatever is unsaved now (before a run or a submission) and report how it went. */
    function flush() {
      const pending = inFlight || Promise.resolve();
      return pending.then(function () {
        blocked = false;
        return saveNow();
      });
    }

    /** Stop saving (after submission or a redirect); pending timers are dropped. */
    function close() {
      closed = true;
      cancelTimers();
      setState("closed");
    }

    return {
      changed: changed,
      flush: flush,
      close: close,
      dropLocalCopy: dropLocalCopy,
      hasUnsaved: function () {
        return !closed && hasUnsaved();
      },
      seq: function () {
        return seq;
      },
      state: function () {
        return state;
      },
    };
  }

  /** The server's reason as plain text; never a stack or a raw body. */
  function detailOf(answer) {
    const body = answer.body;
    if (body && typeof body.detail === "string" && body.detail) return body.detail;
    if (answer.status === 0) return "the server cannot be reached";
    return "the server answered " + answer.status;
  }

  const api = {
    createSaver: createSaver,
    recoverLocalCopy: recoverLocalCopy,
    readLocalCopy: readLocalCopy,
    detailOf: detailOf,
    DEBOUNCE_MS: DEBOUNCE_MS,
    MAX_WAIT_MS: MAX_WAIT_MS,
    BACKOFF_MS: BACKOFF_MS,
    CONFLICT_MESSAGE: CONFLICT_MESSAGE,
  };
  if (typeof module === "object" && module.exports) module.exports = api;
  root.SasslabSaver = api;
})(typeof window !== "undefined" ? window : globalThis);
