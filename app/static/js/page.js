/* What every part of the editor page shares: JSON requests that never throw, the page's
   endpoints, the way scores, times and the server's errors are written for the participant,
   and which toolbar buttons may be pressed. */
(function (root) {
  "use strict";

  /**
   * A function for the page's JSON calls: request(method, url, body) resolves with
   * {status, body} and never rejects; status 0 means no answer at all (the network).
   * options: csrfToken; for tests: fetch.
   */
  function createRequest(options) {
    // Looked up at each call, as a plain fetch() would be.
    const fetchFn =
      options.fetch ||
      function (url, init) {
        return root.fetch(url, init);
      };
    return function request(method, url, body) {
      const init = {
        method: method,
        credentials: "same-origin",
        headers: { Accept: "application/json", "X-CSRF-Token": options.csrfToken },
      };
      if (body !== undefined) {
        init.headers["Content-Type"] = "application/json";
        init.body = JSON.stringify(body);
      }
      return fetchFn(url, init).then(
        function (response) {
          return response.json().then(
            function (json) {
              return { status: response.status, body: json };
            },
            function () {
              return { status: response.status, body: null };
            }
          );
        },
        function () {
          return { status: 0, body: null };
        }
      );
    };
  }

  /** The URL of endpoint name (one of the page's urls) for a run, its "{id}" filled in. */
  function urlFor(urls, name, runId) {
    return urls[name].replace("{id}", encodeURIComponent(String(runId)));
  }

  /** The server's message is written for the participant; its kind is a code for programs. */
  function errorText(error) {
    const where = error.line ? " (line " + error.line + ")" : "";
    return (error.message || "The code could not run.") + where;
  }

  /** A score as the log and the status line show it: three significant digits, whole above 1000. */
  function formatScore(x) {
    if (typeof x !== "number" || !isFinite(x)) return "—";
    return Math.abs(x) >= 1000 ? x.toFixed(0) : String(Number(x.toPrecision(3)));
  }

  /** A moment as hh:mm:ss on a 24-hour clock, in this machine's time zone. */
  function clockTime(date) {
    return date.toLocaleTimeString([], { hour: "2-digit", minute: "2-digit", second: "2-digit", hour12: false });
  }

  /**
   * Which toolbar buttons are disabled, from what the page is doing.
   * flags: timeUp, paused, leaving, runActive, runStarting, replayReady.
   * Returns {run, cancel, watch, submit}, true where the button is disabled.
   */
  function toolbarState(flags) {
    const locked = Boolean(flags.timeUp || flags.paused || flags.leaving);
    return {
      run: locked || Boolean(flags.runActive) || flags.runStarting === true,
      cancel: !flags.runActive,
      watch: !flags.replayReady,
      submit: Boolean(flags.timeUp || flags.leaving),
    };
  }

  const api = {
    createRequest: createRequest,
    urlFor: urlFor,
    errorText: errorText,
    formatScore: formatScore,
    clockTime: clockTime,
    toolbarState: toolbarState,
  };
  if (typeof module === "object" && module.exports) module.exports = api;
  root.SasslabPage = api;
})(typeof window !== "undefined" ? window : globalThis);
