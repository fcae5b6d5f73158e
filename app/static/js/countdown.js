/* The session's countdown.

   The clock is the server's: the page receives the deadline and the server's time, keeps
   the difference between the server's clock and this machine's, and reads both again every
   30 s (a researcher may pause, resume or extend the session). When the time is up here,
   the page saves what is there and waits for the server's automatic submission. */
(function (root) {
  "use strict";

  const TICK_MS = 250; // the display is redrawn this often
  const RESYNC_MS = 30000; // how often the deadline is read again (a researcher may extend it)
  const PAUSED_RESYNC_MS = 5000; // while paused, notice the resume soon
  const AFTER_DEADLINE_POLL_MS = 2000; // waiting for the server's automatic submission
  const WARN_MS = 5 * 60 * 1000;
  const URGENT_MS = 60 * 1000;

  /** Milliseconds as mm:ss, rounded up (0:00.2 left is still 00:01); never negative. */
  function formatRemaining(ms) {
    const total = Math.max(0, Math.ceil(ms / 1000));
    const minutes = Math.floor(total / 60);
    const seconds = total % 60;
    return String(minutes).padStart(2, "0") + ":" + String(seconds).padStart(2, "0");
  }

  /**
   * What the countdown shows for left milliseconds (null: the session has no limit):
   * {text, level}, level being "paused", "urgent" (under a minute), "warn" (under five) or "".
   */
  function countdownView(left, paused) {
    if (left === null) return { text: "no limit", level: "" };
    let level = "";
    if (paused) level = "paused";
    else if (left < URGENT_MS) level = "urgent";
    else if (left < WARN_MS) level = "warn";
    return { text: formatRemaining(left) + (paused ? " paused" : ""), level: level };
  }

  /** The server's clock minus this machine's, from a request sent at sentAt and answered at
      answeredAt: half the round trip is the best guess of when the server read its clock. */
  function clockOffset(serverNow, sentAt, answeredAt) {
    return Date.parse(serverNow) - (sentAt + answeredAt) / 2;
  }

  /**
   * Create the countdown (it starts ticking at start()).
   * options: deadline (ISO text or null), paused, serverNow (ISO text the page was made at),
   *   fetchState() -> Promise<{status, body}> (the session's state from the server),
   *   onRender({text, level}), onPauseChange(paused), onTimeUp() -> Promise (saves the code),
   *   onExtended() (time was added after it ran out here), onSessionOver(redirect),
   *   isLeaving() -> bool; for tests: now, setTimeout, setInterval.
   */
  function createCountdown(options) {
    const now = options.now || Date.now;
    const setTimer = options.setTimeout || root.setTimeout.bind(root);
    const setRepeating = options.setInterval || root.setInterval.bind(root);

    let offset = 0; // server time minus this machine's time, in ms
    let deadline = options.deadline ? Date.parse(options.deadline) : null;
    let paused = Boolean(options.paused);
    let pausedRemaining = null; // frozen while paused
    let timeUp = false;

    function serverNow() {
      return now() + offset;
    }

    /** Milliseconds left, or null when the session has no limit. */
    function remaining() {
      if (deadline === null) return null;
      if (paused && pausedRemaining !== null) return pausedRemaining;
      return deadline - serverNow();
    }

    function render() {
      const left = remaining();
      options.onRender(countdownView(left, paused));
      if (left !== null && left <= 0 && !paused && !timeUp) reachTimeUp();
    }

    /** Time is up: save what is there, then follow the server (it submits at the deadline). */
    function reachTimeUp() {
      timeUp = true;
      Promise.resolve(options.onTimeUp()).then(waitForSubmission);
    }

    function waitForSubmission() {
      if (options.isLeaving()) return;
      sync().then(function () {
        if (options.isLeaving()) return;
        if (timeUp) setTimer(waitForSubmission, AFTER_DEADLINE_POLL_MS);
      });
    }

    /** Apply the server's view of time: deadline, pause, and this machine's clock error. */
    function applyTiming(state, sentAt, answeredAt) {
      if (state.server_now) offset = clockOffset(state.server_now, sentAt, answeredAt);
      deadline = state.deadline ? Date.parse(state.deadline) : null;
      const wasPaused = paused;
      paused = Boolean(state.paused);
      pausedRemaining = paused && deadline !== null ? deadline - serverNow() : null;
      if (paused !== wasPaused) options.onPauseChange(paused);
      if (timeUp && (deadline === null || deadline > serverNow())) {
        // A researcher extended the time after it ran out here: editing resumes.
        timeUp = false;
        options.onExtended();
      }
    }

    /** Read the session's state from the server and apply it; resolves when done. */
    function sync() {
      const sentAt = now();
      return options.fetchState().then(function (answer) {
        if (answer.status !== 200 || !answer.body) return;
        const state = answer.body;
        if (state.status === "submitted" || state.redirect) {
          options.onSessionOver(state.redirect);
          return;
        }
        applyTiming(state, sentAt, now());
        render();
      });
    }

    function scheduleSync() {
      setTimer(
        function () {
          sync().then(scheduleSync);
        },
        paused ? PAUSED_RESYNC_MS : RESYNC_MS
      );
    }

    /** Show the time left from now on and keep it in step with the server. */
    function start() {
      offset = options.serverNow ? Date.parse(options.serverNow) - now() : 0;
      if (paused && deadline !== null) pausedRemaining = deadline - serverNow();
      if (paused) options.onPauseChange(true);
      render();
      setRepeating(render, TICK_MS);
      scheduleSync();
    }

    return {
      start: start,
      sync: sync,
      remaining: remaining,
      /** {deadline (ms since 1970 or null), paused, timeUp, offset}. */
      state: function () {
        return { deadline: deadline, paused: paused, timeUp: timeUp, offset: offset };
      },
    };
  }

  const api = {
    createCountdown: createCountdown,
    formatRemaining: formatRemaining,
    countdownView: countdownView,
    clockOffset: clockOffset,
    TICK_MS: TICK_MS,
    RESYNC_MS: RESYNC_MS,
    PAUSED_RESYNC_MS: PAUSED_RESYNC_MS,
    AFTER_DEADLINE_POLL_MS: AFTER_DEADLINE_POLL_MS,
    WARN_MS: WARN_MS,
    URGENT_MS: URGENT_MS,
  };
  if (typeof module === "object" && module.exports) module.exports = api;
  root.SasslabCountdown = api;
})(typeof window !== "undefined" ? window : globalThis);
