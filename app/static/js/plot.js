/* The learning curve beside the editor (Plotly, served by the platform).

   Raw series only, no smoothing: participants compare their agent with the baseline point
   by point. The baseline is dashed grey; earlier runs of this session stay visible, thin and
   faded; the current run is bold and grows batch by batch (Plotly.extendTraces, so a new
   point never redraws the whole chart). A run with several repetitions draws one line per
   repetition, so no point is averaged away before the run ends. */
(function (root) {
  "use strict";

  // Okabe-Ito colours: distinguishable with the common colour-vision deficiencies.
  const RUN_COLOURS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"];
  const BASELINE_COLOUR = "#8a8f98";
  const CURRENT_WIDTH = 3;
  const EARLIER_WIDTH = 1.5;
  const EARLIER_OPACITY = 0.45;
  const FLUSH_MS = 150; // new points are drawn together, at most this often

  function runColour(number) {
    return RUN_COLOURS[(number - 1) % RUN_COLOURS.length];
  }

  function hoverTemplate(name, scoreLabel) {
    return name + "<br>games %{x}<br>" + scoreLabel + " %{y:.4g}<extra></extra>";
  }

  function baselineTrace(baseline, scoreLabel) {
    return {
      name: "baseline (Q)",
      x: baseline.games.slice(),
      y: baseline.score.slice(),
      mode: "lines",
      line: { color: BASELINE_COLOUR, width: 2, dash: "dash" },
      hovertemplate: hoverTemplate("baseline (Q)", scoreLabel),
    };
  }

  function runTrace(number, repetition, games, score, current, scoreLabel) {
    const name = "run #" + number;
    return {
      name: name,
      legendgroup: name,
      showlegend: repetition === 0,
      x: games.slice(),
      y: score.slice(),
      mode: "lines+markers",
      marker: { size: current ? 6 : 3 },
      line: { color: runColour(number), width: current ? CURRENT_WIDTH : EARLIER_WIDTH },
      opacity: current ? 1 : EARLIER_OPACITY,
      hovertemplate: hoverTemplate(repetition === 0 ? name : name + " (repetition " + (repetition + 1) + ")", scoreLabel),
    };
  }

  function baseLayout(options) {
    const layout = {
      margin: { l: 64, r: 16, t: 40, b: 48 },
      font: { family: "system-ui, -apple-system, 'Segoe UI', Roboto, sans-serif", size: 13, color: "#1d2330" },
      paper_bgcolor: "#ffffff",
      plot_bgcolor: "#ffffff",
      xaxis: { title: { text: "games" }, zeroline: false, gridcolor: "#e6e9ee", rangemode: "tozero" },
      yaxis: { title: { text: options.scoreLabel }, zeroline: false, gridcolor: "#e6e9ee", type: "linear" },
      showlegend: true, // even the baseline alone is named
      legend: { orientation: "h", x: 0, xanchor: "left", y: 1.02, yanchor: "bottom" },
      hovermode: "closest",
      annotations: [],
    };
    if (options.lowerIsBetter) {
      // Said on the chart itself: a falling curve is the good news here. Top right, where
      // falling curves leave room.
      layout.annotations.push({
        text: "lower is better",
        xref: "paper",
        yref: "paper",
        x: 1,
        y: 1,
        xanchor: "right",
        yanchor: "top",
        showarrow: false,
        bgcolor: "#fff4dc",
        borderpad: 3,
        font: { size: 13, color: "#8a5a00" },
      });
    }
    return layout;
  }

  /**
   * Draw the chart in element.
   * options: scoreLabel, lowerIsBetter, baseline {games, score} or null,
   *   earlierRuns [{id, number, games, score}]; for tests: Plotly, setTimeout, clearTimeout.
   * Returns the chart's handle, or null when Plotly did not load (the editor still works).
   */
  function createPlot(element, options) {
    const Plotly = options.Plotly || root.Plotly;
    if (!Plotly) return null;
    const setTimer = options.setTimeout || root.setTimeout.bind(root);
    const clearTimer = options.clearTimeout || root.clearTimeout.bind(root);
    const traces = [];
    const traceOf = new Map(); // "runId:repetition" -> trace index
    const seen = new Set(); // "runId:repetition:index": a reconnect may send a batch twice
    const pending = new Map(); // trace index -> {x: [], y: []} not drawn yet
    let flushTimer = null;
    let currentRun = null;

    if (options.baseline && options.baseline.games && options.baseline.games.length) {
      traces.push(baselineTrace(options.baseline, options.scoreLabel));
    }
    (options.earlierRuns || []).forEach(function (run) {
      traceOf.set(run.id + ":0", traces.length);
      traces.push(runTrace(run.number, 0, run.games || [], run.score || [], false, options.scoreLabel));
    });

    Plotly.newPlot(element, traces, baseLayout(options), {
      responsive: true,
      displaylogo: false,
      modeBarButtonsToRemove: ["select2d", "lasso2d", "toggleSpikelines"],
    });

    /** Fade the previous current run: only one line is bold at a time. */
    function fadeCurrent() {
      if (!currentRun) return;
      flush();
      const indices = [];
      traceOf.forEach(function (index, key) {
        if (key.split(":")[0] === String(currentRun.id)) indices.push(index);
      });
      if (indices.length) {
        Plotly.restyle(element, { "line.width": EARLIER_WIDTH, opacity: EARLIER_OPACITY, "marker.size": 3 }, indices);
      }
      currentRun = null;
    }

    /* A Pursuit run sends 1,000 points in a few seconds, up to hundreds in one burst:
       redrawing the chart per point froze the page for a minute. Points are queued and
       drawn together, at most every FLUSH_MS. */
    function queuePoint(index, x, y) {
      if (!pending.has(index)) pending.set(index, { x: [], y: [] });
      pending.get(index).x.push(x);
      pending.get(index).y.push(y);
      if (flushTimer === null) flushTimer = setTimer(flush, FLUSH_MS);
    }

    function flush() {
      if (flushTimer !== null) clearTimer(flushTimer);
      flushTimer = null;
      if (!pending.size) return;
      const indices = Array.from(pending.keys());
      const update = { x: indices.map((i) => pending.get(i).x), y: indices.map((i) => pending.get(i).y) };
      pending.clear();
      Plotly.extendTraces(element, update, indices);
    }

    function addTrace(run, repetition, games, score) {
      flush();
      const index = element.data.length;
      Plotly.addTraces(element, runTrace(run.number, repetition, games, score, true, options.scoreLabel));
      traceOf.set(run.id + ":" + repetition, index);
      return index;
    }

    return {
      /** Begin the bold line of run number n (restarting it if it was drawn already). */
      startRun: function (runId, number) {
        if (currentRun && currentRun.id === runId) return;
        fadeCurrent();
        currentRun = { id: runId, number: number };
        if (!traceOf.has(runId + ":0")) addTrace(currentRun, 0, [], []);
      },

      /** Append one batch's point to the current run's line of its repetition. */
      addPoint: function (batch) {
        if (!currentRun) return;
        const repetition = batch.repetition || 0;
        const key = currentRun.id + ":" + repetition;
        const once = key + ":" + batch.index;
        if (seen.has(once)) return;
        seen.add(once);
        if (!traceOf.has(key)) {
          addTrace(currentRun, repetition, [batch.games], [batch.score]);
          return;
        }
        queuePoint(traceOf.get(key), batch.games, batch.score);
      },

      /** Draw every point received so far at once (at a run's end). */
      flush: flush,

      /** Switch the y axis between linear and log (long tails of lower-is-better scores). */
      setLogScale: function (on) {
        // On a log axis only 2 and 5 are labelled between the decades: fewer, legible ticks.
        Plotly.relayout(element, { "yaxis.type": on ? "log" : "linear", "yaxis.dtick": on ? "D2" : null, "yaxis.autorange": true });
      },

      /** Points of run id's first repetition, for tests and the log. */
      pointsOf: function (runId) {
        flush();
        const index = traceOf.get(runId + ":0");
        return index === undefined ? 0 : element.data[index].x.length;
      },
    };
  }

  const api = { createPlot: createPlot, runColour: runColour, FLUSH_MS: FLUSH_MS };
  if (typeof module === "object" && module.exports) module.exports = api;
  root.SasslabPlot = api;
})(typeof window !== "undefined" ? window : globalThis);
