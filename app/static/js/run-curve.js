/* One run's researcher page: its curve (score against games, from the page's own data) and the
   test game of its trained agent, fetched and drawn by replay.js's player. */
"use strict";
(function () {
  const curve = JSON.parse(document.getElementById("run-curve").textContent);
  const plot = document.getElementById("run-plot");
  if (!curve.games.length || typeof Plotly === "undefined") {
    plot.textContent = curve.games.length ? "" : "No points were measured.";
    return;
  }
  Plotly.newPlot(
    plot,
    [{ x: curve.games, y: curve.score, mode: "lines", name: "score" }],
    { margin: { t: 10, r: 10, b: 40, l: 50 }, xaxis: { title: "games" }, yaxis: { title: "score" }, height: 260 },
    { displayModeBar: false, responsive: true }
  );
})();

(function () {
  const host = document.getElementById("run-replay");
  if (!host || !window.SasslabReplay) {
    return;
  }
  fetch(host.dataset.url, { headers: { Accept: "application/json" } })
    .then(function (response) {
      if (!response.ok) {
        throw new Error("the game could not be loaded (" + response.status + ")");
      }
      return response.json();
    })
    .then(function (game) {
      host.textContent = "";
      window.SasslabReplay.mount(host, game);
    })
    .catch(function (error) {
      host.textContent = String(error.message || error);
    });
})();
