/* The game player: one greedy test game of a participant's trained agent, frame by frame.

   window.SasslabReplay.mount(container, replay) draws the replay on a canvas and adds the
   controls (play/pause, step back and forward, a slider over the frames, the speed, the
   move counter, what happened in the move, the game's outcome). It returns
   {show(index), play(), pause(), destroy()}.

   replay = {"domain": "soccer-v1" | "pursuit-v1" | "mario-v1", "frames": [...], "outcome": "...",
             "truncated": bool, "moves": n}; the frame formats are described in
   app/rl/frames.py; app/tutorials/svg.py draws the SVG pictures this canvas imitates (same colours, same letters),
   so that the tutorial's pictures and the player look alike. Other domains register their
   own drawing in window.SasslabReplayDomains (replay-mario.js, loaded before this file).

   No libraries: the page may be used offline, and the player must stay small. */
(function (root) {
  "use strict";

  // Keep in step with COLOURS in app/tutorials/svg.py (Okabe-Ito: readable with the common
  // colour-vision deficiencies; every piece also carries a letter).
  const COLOURS = {
    pitch: "#3f8f4f", line: "rgba(217, 234, 220, 0.35)", goal: "#f4f4f4", goalEdge: "#222222",
    me: "#0072B2", opp: "#D55E00", ball: "#ffffff", ballEdge: "#111111",
    grid: "#f7f5ef", gridLine: "#c9c4b5", predator1: "#0072B2", predator2: "#CC79A7",
    prey: "#009E73", text: "#1a1a1a", caught: "#E69F00",
  };
  const MARGIN = 28;
  const BOARDS = {
    // cell size in pixels, board size in cells, cells of room left and right (soccer's goals)
    "soccer-v1": { cell: 44, columns: 8, rows: 8, side: 1, every: 1 },
    "pursuit-v1": { cell: 24, columns: 20, rows: 20, side: 0, every: 5 },
  };
  // Milliseconds per frame at speed 1: a soccer game is short; a pursuit game may be 600 frames.
  const FRAME_MS = { "soccer-v1": 600, "pursuit-v1": 180 };
  const SPEEDS = [0.25, 0.5, 1, 2, 4, 8];
  const GOAL_ROWS = [3, 4];

  /* ---------- Geometry ---------- */

  function geometry(domain) {
    const board = BOARDS[domain];
    const originX = MARGIN + board.side * board.cell;
    return {
      board: board,
      originX: originX,
      originY: MARGIN,
      width: 2 * originX + board.columns * board.cell,
      height: 2 * MARGIN + board.rows * board.cell,
    };
  }

  // Pixel centre of board cell (x, y); x may be -1 or 8 for soccer's goals.
  function centre(geo, x, y) {
    const cell = geo.board.cell;
    return [geo.originX + (x + 0.5) * cell, geo.originY + (y + 0.5) * cell];
  }

  /* ---------- Drawing ---------- */

  function text(ctx, label, x, y, size, colour, bold) {
    ctx.fillStyle = colour;
    ctx.font = (bold ? "bold " : "") + size + "px sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.fillText(label, x, y);
  }

  function gridLines(ctx, geo, colour) {
    const b = geo.board;
    ctx.strokeStyle = colour;
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let i = 1; i < b.columns; i += 1) {
      ctx.moveTo(geo.originX + i * b.cell, geo.originY);
      ctx.lineTo(geo.originX + i * b.cell, geo.originY + b.rows * b.cell);
    }
    for (let j = 1; j < b.rows; j += 1) {
      ctx.moveTo(geo.originX, geo.originY + j * b.cell);
      ctx.lineTo(geo.originX + b.columns * b.cell, geo.originY + j * b.cell);
    }
    ctx.stroke();
  }

  // Column numbers above the board, row numbers left of it: the x and y of the states.
  function axisLabels(ctx, geo) {
    const b = geo.board;
    const size = Math.min(12, b.cell * 0.5);
    const left = geo.originX - b.side * b.cell - MARGIN / 2;
    for (let x = 0; x < b.columns; x += b.every) {
      text(ctx, String(x), centre(geo, x, 0)[0], geo.originY - MARGIN / 2, size, COLOURS.text);
    }
    for (let y = 0; y < b.rows; y += b.every) {
      text(ctx, String(y), left, centre(geo, 0, y)[1], size, COLOURS.text);
    }
    ctx.save();
    ctx.font = "italic " + size + "px sans-serif";
    ctx.fillText("x", geo.originX + b.columns * b.cell + MARGIN / 2 - 4, geo.originY - MARGIN / 2);
    ctx.fillText("y", left, geo.originY + b.rows * b.cell + MARGIN / 2);
    ctx.restore();
  }

  // A round piece with a letter, like svg.py's Canvas.token.
  function token(ctx, geo, cell, colour, letter, scale, dx) {
    const c = centre(geo, cell[0] + (dx || 0), cell[1]);
    const radius = geo.board.cell * scale;
    ctx.beginPath();
    ctx.arc(c[0], c[1], radius, 0, 2 * Math.PI);
    ctx.fillStyle = colour;
    ctx.fill();
    ctx.lineWidth = 2;
    ctx.strokeStyle = "#ffffff";
    ctx.stroke();
    text(ctx, letter, c[0], c[1], radius * 1.1, "#ffffff", true);
  }

  function drawSoccer(ctx, geo, frame) {
    const cell = geo.board.cell;
    ctx.fillStyle = COLOURS.pitch;
    ctx.fillRect(geo.originX, geo.originY, 8 * cell, 8 * cell);
    gridLines(ctx, geo, COLOURS.line);
    [-1, 8].forEach(function (x) {
      const left = geo.originX + x * cell;
      const top = geo.originY + GOAL_ROWS[0] * cell;
      ctx.fillStyle = COLOURS.goal;
      ctx.fillRect(left, top, cell, 2 * cell);
      ctx.lineWidth = 2;
      ctx.strokeStyle = COLOURS.goalEdge;
      ctx.strokeRect(left, top, cell, 2 * cell);
      const c = centre(geo, x, GOAL_ROWS[0] + 0.5);
      ctx.save();
      ctx.translate(c[0], c[1]);
      ctx.rotate(-Math.PI / 2);
      text(ctx, "GOAL", 0, 0, cell * 0.24, COLOURS.text);
      ctx.restore();
    });
    axisLabels(ctx, geo);
    const together = frame.me[0] === frame.opp[0] && frame.me[1] === frame.opp[1];
    token(ctx, geo, frame.me, COLOURS.me, "Y", 0.34, together ? -0.18 : 0);
    token(ctx, geo, frame.opp, COLOURS.opp, "O", 0.34, together ? 0.18 : 0);
    drawBall(ctx, geo, frame);
  }

  // The ball at its holder's feet, or in the goal it went into (a scoring move leaves the
  // players where they were).
  function drawBall(ctx, geo, frame) {
    const holder = frame.ball === "me" ? frame.me : frame.opp;
    let c;
    if (frame.reward) c = centre(geo, frame.reward > 0 ? 8 : -1, holder[1]);
    else c = centre(geo, holder[0] + 0.32, holder[1] + 0.3);
    ctx.beginPath();
    ctx.arc(c[0], c[1], geo.board.cell * 0.14, 0, 2 * Math.PI);
    ctx.fillStyle = COLOURS.ball;
    ctx.fill();
    ctx.lineWidth = 2;
    ctx.strokeStyle = COLOURS.ballEdge;
    ctx.stroke();
  }

  function drawPursuit(ctx, geo, frame) {
    const b = geo.board;
    ctx.fillStyle = COLOURS.grid;
    ctx.fillRect(geo.originX, geo.originY, b.columns * b.cell, b.rows * b.cell);
    gridLines(ctx, geo, COLOURS.gridLine);
    ctx.strokeStyle = COLOURS.gridLine;
    ctx.strokeRect(geo.originX, geo.originY, b.columns * b.cell, b.rows * b.cell);
    axisLabels(ctx, geo);
    const caught = Boolean(frame.caught_by);
    if (caught) {
      ctx.lineWidth = 3;
      ctx.strokeStyle = COLOURS.caught;
      ctx.strokeRect(geo.originX + frame.prey[0] * b.cell, geo.originY + frame.prey[1] * b.cell, b.cell, b.cell);
    }
    drawPrey(ctx, geo, frame.prey, caught);
    const first = frame.predators[0];
    const second = frame.predators[1];
    const shared = first[0] === second[0] && first[1] === second[1];
    token(ctx, geo, first, COLOURS.predator1, "1", 0.42, shared ? -0.2 : 0);
    token(ctx, geo, second, COLOURS.predator2, "2", 0.42, shared ? 0.2 : 0);
  }

  // A diamond with a P; once caught, small in a corner of the cell, under its captor.
  function drawPrey(ctx, geo, prey, small) {
    const cell = geo.board.cell;
    let c = centre(geo, prey[0], prey[1]);
    const radius = cell * (small ? 0.26 : 0.46);
    if (small) c = [c[0] + cell * 0.28, c[1] - cell * 0.28];
    ctx.beginPath();
    ctx.moveTo(c[0], c[1] - radius);
    ctx.lineTo(c[0] + radius, c[1]);
    ctx.lineTo(c[0], c[1] + radius);
    ctx.lineTo(c[0] - radius, c[1]);
    ctx.closePath();
    ctx.fillStyle = COLOURS.prey;
    ctx.fill();
    ctx.lineWidth = 1.5;
    ctx.strokeStyle = "#ffffff";
    ctx.stroke();
    if (!small) text(ctx, "P", c[0], c[1], radius * 0.9, "#ffffff", true);
  }

  /* ---------- Words ---------- */

  function lower(name) {
    return name ? String(name).toLowerCase() : "?";
  }

  // What happened in the move that led to this frame, in plain words.
  function describeMove(domain, frame) {
    if (domain === "soccer-v1") {
      if (frame.action == null) {
        return "Kick-off: " + (frame.ball === "me" ? "you have" : "the opponent has") + " the ball.";
      }
      const order = frame.first === "me" ? "you moved first" : "the opponent moved first";
      let line = "You: " + lower(frame.action) + ", opponent: " + lower(frame.opp_action) + " (" + order + "). ";
      if (frame.reward > 0) line += "You scored: reward +1.";
      else if (frame.reward < 0) line += "The opponent scored: reward -1.";
      else line += (frame.ball === "me" ? "You have" : "The opponent has") + " the ball. Reward 0.";
      return line;
    }
    if (frame.actions == null) return "Start: the prey and both predators on random cells.";
    let words = "Prey: " + lower(frame.prey_action) + "; predator 1: " + lower(frame.actions[0]) +
      ", predator 2: " + lower(frame.actions[1]) + ". ";
    if (frame.caught_by) words += "Predator " + frame.caught_by + " caught the prey: reward +1 to both.";
    else words += "Reward 0.";
    return words;
  }

  function counterText(domain, index, frames) {
    const unit = domain === "soccer-v1" ? "Move " : "Step ";
    return unit + frames[index].t + " of " + frames[frames.length - 1].t;
  }

  function outcomeText(replay) {
    let words = "Result: " + replay.outcome + ".";
    if (replay.truncated) {
      const shown = replay.frames[replay.frames.length - 1].t;
      words += " The replay shows the first " + shown + " of " + (replay.moves || "more") + ".";
    }
    return words;
  }

  /* ---------- The player ---------- */

  function element(tag, attributes, text) {
    const node = document.createElement(tag);
    Object.keys(attributes || {}).forEach(function (name) {
      node.setAttribute(name, attributes[name]);
    });
    if (text != null) node.textContent = text;
    return node;
  }

  function button(label, title) {
    return element("button", { type: "button", class: "button", title: title, "aria-label": title }, label);
  }

  // A registered domain's drawing, or the board games' (soccer, pursuit) of this file.
  function drawerOf(replay) {
    const registered = (root.SasslabReplayDomains || {})[replay.domain];
    if (registered) {
      return {
        geometry: registered.geometry(replay),
        draw: function (ctx, geo, frame, index) { registered.draw(ctx, geo, frame, replay, index); },
        describe: registered.describe,
        counter: function (index, frames) { return registered.unit + frames[index].t + " of " + frames[frames.length - 1].t; },
        frameMs: registered.frameMs,
      };
    }
    const domain = replay.domain;
    return {
      geometry: geometry(domain),
      draw: function (ctx, geo, frame) {
        if (domain === "soccer-v1") drawSoccer(ctx, geo, frame);
        else drawPursuit(ctx, geo, frame);
      },
      describe: function (frame) { return describeMove(domain, frame); },
      counter: function (index, frames) { return counterText(domain, index, frames); },
      frameMs: FRAME_MS[domain],
    };
  }

  function check(replay) {
    const known = replay && (BOARDS[replay.domain] || (root.SasslabReplayDomains || {})[replay.domain]);
    if (!known || !Array.isArray(replay.frames) || replay.frames.length === 0) {
      throw new Error("not a replay this player can show");
    }
  }

  function mount(container, replay) {
    check(replay);
    const frames = replay.frames;
    const drawer = drawerOf(replay);
    const geo = drawer.geometry;
    const state = { index: 0, timer: null, speed: 1 };

    // Built once; show() only redraws and rewrites the texts.
    const wrapper = element("div", { class: "replay-player" });
    const canvas = element("canvas", { tabindex: "0", role: "img", class: "replay-canvas" });
    canvas.style.width = "100%";
    canvas.style.maxWidth = geo.width + "px";
    canvas.style.height = "auto";
    canvas.style.display = "block";
    const ctx = setUpCanvas(canvas, geo);

    const controls = element("div", { class: "row replay-controls", role: "group", "aria-label": "Replay controls" });
    const back = button("\u25C0 Back", "Step back (left arrow)");
    const toggle = button("\u25B6 Play", "Play or pause (space)");
    const forward = button("Forward \u25B6", "Step forward (right arrow)");
    const slider = element("input", {
      type: "range", min: "0", max: String(frames.length - 1), value: "0", step: "1",
      class: "replay-slider", "aria-label": "Frame",
    });
    // The slider gets a line of its own: a pursuit game has hundreds of frames.
    slider.style.width = "100%";
    slider.style.maxWidth = geo.width + "px";
    slider.style.display = "block";
    slider.style.margin = "0.5rem 0";
    const speedLabel = element("label", { class: "inline" }, "Speed ");
    const speed = element("select", { "aria-label": "Speed" });
    SPEEDS.forEach(function (value) {
      const option = element("option", { value: String(value) }, value + "\u00D7");
      if (value === 1) option.selected = true;
      speed.appendChild(option);
    });
    speedLabel.appendChild(speed);
    const counter = element("span", { class: "replay-counter muted" });
    [back, toggle, forward, speedLabel, counter].forEach(function (node) {
      controls.appendChild(node);
    });
    const move = element("p", { class: "replay-move", "aria-live": "polite" });
    const outcome = element("p", { class: "replay-outcome" }, outcomeText(replay));
    outcome.style.fontWeight = "600";
    [canvas, slider, controls, move, outcome].forEach(function (node) {
      wrapper.appendChild(node);
    });
    container.appendChild(wrapper);

    function show(index) {
      state.index = Math.max(0, Math.min(frames.length - 1, index));
      const frame = frames[state.index];
      ctx.clearRect(0, 0, geo.width, geo.height);
      drawer.draw(ctx, geo, frame, state.index);
      slider.value = String(state.index);
      counter.textContent = drawer.counter(state.index, frames);
      const words = drawer.describe(frame);
      move.textContent = words;
      canvas.setAttribute("aria-label", counter.textContent + ". " + words);
    }

    function tick() {
      if (state.index >= frames.length - 1) {
        pause();
        return;
      }
      show(state.index + 1);
      state.timer = window.setTimeout(tick, drawer.frameMs / state.speed);
    }

    function play() {
      if (state.timer !== null) return;
      if (state.index >= frames.length - 1) show(0); // playing a finished game starts it again
      toggle.textContent = "\u275A\u275A Pause";
      move.setAttribute("aria-live", "off"); // a screen reader hears the moves when paused, not a flood
      state.timer = window.setTimeout(tick, drawer.frameMs / state.speed);
    }

    function pause() {
      if (state.timer !== null) window.clearTimeout(state.timer);
      state.timer = null;
      toggle.textContent = "\u25B6 Play";
      move.setAttribute("aria-live", "polite");
    }

    function step(delta) {
      pause();
      show(state.index + delta);
    }

    // The canvas takes the keys too, so the game can be followed without the mouse.
    function onKey(event) {
      const keys = {
        ArrowLeft: function () { step(-1); },
        ArrowRight: function () { step(1); },
        Home: function () { pause(); show(0); },
        End: function () { pause(); show(frames.length - 1); },
        " ": function () { if (state.timer === null) play(); else pause(); },
      };
      if (keys[event.key]) {
        event.preventDefault();
        keys[event.key]();
      }
    }

    const listeners = [
      [back, "click", function () { step(-1); }],
      [forward, "click", function () { step(1); }],
      [toggle, "click", function () { if (state.timer === null) play(); else pause(); }],
      [slider, "input", function () { pause(); show(Number(slider.value)); }],
      [speed, "change", function () { state.speed = Number(speed.value) || 1; }],
      [canvas, "keydown", onKey],
    ];
    listeners.forEach(function (l) { l[0].addEventListener(l[1], l[2]); });

    function destroy() {
      pause();
      listeners.forEach(function (l) { l[0].removeEventListener(l[1], l[2]); });
      if (wrapper.parentNode) wrapper.parentNode.removeChild(wrapper);
    }

    show(0);
    return { show: show, play: play, pause: pause, destroy: destroy };
  }

  // A canvas sharp on high-density screens: its pixels are the device's, its drawing units
  // the SVG's.
  function setUpCanvas(canvas, geo) {
    const ratio = root.devicePixelRatio || 1;
    canvas.width = Math.round(geo.width * ratio);
    canvas.height = Math.round(geo.height * ratio);
    const ctx = canvas.getContext("2d");
    ctx.scale(ratio, ratio);
    return ctx;
  }

  const api = { mount: mount, describeMove: describeMove, outcomeText: outcomeText, geometry: geometry };
  root.SasslabReplay = api;
  if (typeof module === "object" && module.exports) module.exports = api; // node's tests
})(typeof window !== "undefined" ? window : globalThis);
