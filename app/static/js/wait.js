/* The wait page: show the next session's opening time in the participant's own time zone.
   A file of its own, since the pages' Content-Security-Policy runs no inline script. */
(function () {
  "use strict";
  const el = document.getElementById("opens-at");
  if (el) {
    el.textContent = new Date(el.getAttribute("datetime")).toLocaleString(undefined, {
      dateStyle: "full",
      timeStyle: "short",
    });
  }
})();
