/* The live monitor: draws the rows the server sent with the page, then asks for them again
   every 2 s (the same filter and page), so that the researcher never reloads. */
"use strict";
(function () {
  const REFRESH_MS = 2000;
  const SVG = "http://www.w3.org/2000/svg";
  const initial = JSON.parse(document.getElementById("monitor-data").textContent);
  const params = new URLSearchParams(window.location.search);
  const base = window.location.pathname;

  function cell(row, text, className) {
    const td = document.createElement("td");
    if (className) {
      td.className = className;
    }
    if (text instanceof Node) {
      td.appendChild(text);
    } else {
      td.textContent = text === null || text === undefined ? "" : String(text);
    }
    row.appendChild(td);
    return td;
  }

  function minutes(seconds, paused) {
    if (seconds === null) {
      return "";
    }
    const m = Math.floor(seconds / 60);
    const s = String(Math.max(0, seconds % 60)).padStart(2, "0");
    return m + ":" + s + (paused ? " (paused)" : "");
  }

  /** The latest run's curve as a small line. */
  function sparkline(points) {
    const svg = document.createElementNS(SVG, "svg");
    svg.setAttribute("width", "80");
    svg.setAttribute("height", "20");
    svg.setAttribute("class", "sparkline");
    if (points.length > 1) {
      const low = Math.min.apply(null, points);
      const high = Math.max.apply(null, points);
      const span = high - low || 1;
      const path = points.map(function (v, i) {
        return (i * 80 / (points.length - 1)).toFixed(1) + "," + (19 - (v - low) * 18 / span).toFixed(1);
      });
      const line = document.createElementNS(SVG, "polyline");
      line.setAttribute("points", path.join(" "));
      svg.appendChild(line);
    }
    return svg;
  }

  function latest(run, curve) {
    const span = document.createElement("span");
    if (!run) {
      return span;
    }
    span.textContent = "#" + run.id + " " + run.status + " ";
    span.appendChild(sparkline(curve));
    return span;
  }

  function participantLink(row) {
    const a = document.createElement("a");
    a.href = base.replace(/\/monitor$/, "/participants/" + row.id);
    a.textContent = row.pseudonym;
    return a;
  }

  function draw(data) {
    const body = document.getElementById("monitor-rows");
    const rows = document.createDocumentFragment();
    data.rows.forEach(function (row) {
      const tr = document.createElement("tr");
      tr.id = row.pseudonym;
      cell(tr, participantLink(row));
      cell(tr, row.group);
      cell(tr, row.status + (row.session && row.status !== "completed" ? " (session " + row.session + ")" : ""), "status");
      cell(tr, row.condition);
      cell(tr, minutes(row.remaining_seconds, row.paused), "time-left");
      cell(tr, row.runs, "runs");
      cell(tr, latest(row.latest_run, row.curve), "latest-run");
      cell(tr, row.last_error, "last-error");
      cell(tr, row.last_seen ? new Date(row.last_seen).toLocaleTimeString() : "");
      rows.appendChild(tr);
    });
    body.replaceChildren(rows);
    const q = data.queue;
    document.getElementById("monitor-queue").textContent =
      "Workers alive: " + q.workers + " · runs queued: " + q.queued + " · running: " + q.running +
      " · stuck: " + q.stuck + " · failed in the last hour: " + q.failed_last_hour;
    document.getElementById("monitor-total").textContent = data.total + " participant" + (data.total === 1 ? "" : "s");
    document.getElementById("monitor-updated").textContent = "as of " + new Date(data.at).toLocaleTimeString();
    drawPages(data);
  }

  function drawPages(data) {
    const holder = document.getElementById("monitor-pages");
    holder.replaceChildren();
    if (data.pages <= 1) {
      return;
    }
    holder.append("Page " + data.page + " of " + data.pages + ": ");
    [[data.page - 1, "previous"], [data.page + 1, "next"]].forEach(function (pair) {
      if (pair[0] < 1 || pair[0] > data.pages) {
        return;
      }
      const next = new URLSearchParams(params);
      next.set("page", String(pair[0]));
      const a = document.createElement("a");
      a.href = base + "?" + next.toString();
      a.textContent = pair[1];
      holder.append(a, " ");
    });
  }

  function refresh() {
    fetch(base + ".json?" + params.toString(), { credentials: "same-origin", headers: { Accept: "application/json" } })
      .then(function (answer) {
        return answer.ok ? answer.json() : null;
      })
      .then(function (data) {
        if (data) {
          draw(data);
        }
      })
      .catch(function () {
        document.getElementById("monitor-updated").textContent = "not updated: the server did not answer";
      })
      .finally(function () {
        window.setTimeout(refresh, REFRESH_MS);
      });
  }

  draw(initial);
  window.setTimeout(refresh, REFRESH_MS);
})();
