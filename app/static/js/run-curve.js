/* One run's curve on its researcher page: score against games, from the page's own data. */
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
