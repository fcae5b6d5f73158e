/* Mario's frames for the game player (replay.js): a window of the level that follows Mario.

   Loaded before replay.js, it registers itself in window.SasslabReplayDomains["mario-v1"]
   with the player's four needs: geometry, draw, describe (the tick in words) and the
   milliseconds a frame lasts. The replay carries the level once ({"level": {"cells": [...]}},
   one string per column, a base-36 digit per cell kind from the top row down) and each
   frame the cells that changed on its tick (a bumped block, a coin taken); the frame format
   is in app/rl/domains/mario/replay.py. The look is app/tutorials/mario.py's. */
(function (root) {
  "use strict";

  const CELL = 16;
  const SCALE = 2;
  const COLUMNS = 20;
  const ROWS = 15;
  const HUD = 28;
  // Keep in step with CELL_COLOURS in app/tutorials/mario.py.
  const CELL_COLOURS = {
    1: "#a0642d", 2: "#4f9d3a", 3: "#b9dca6", 4: "#b5562b", 5: "#b5562b", 6: "#b5562b",
    7: "#e6a817", 8: "#e6a817", 9: "#8c7a66", 10: "#2f8f46",
  };
  const QUESTION = { 7: true, 8: true };
  const COIN = 11;
  const SKY = "#cfe8f7";
  const MODE_COLOURS = { small: "#D55E00", big: "#0072B2", fire: "#CC79A7" };
  const ENEMY_COLOURS = { goomba: "#6b3e1f", flower: "#c0392b" };
  const ENEMY_SIZES = { goomba: [13, 12], flower: [13, 12] };  // 1.6 x the 8-pixel box, as the SVG draws them

  function geometry() {
    return { width: COLUMNS * CELL * SCALE, height: ROWS * CELL * SCALE + HUD };
  }

  // The level's cells as they stand at frame ``index``: the start, with every change up to it.
  function cellsAt(replay, index) {
    const memo = replay._cells || (replay._cells = { index: -1, grid: null });
    if (memo.grid === null || index < memo.index) {
      memo.grid = replay.level.cells.map(function (column) {
        return Array.from(column, function (digit) { return parseInt(digit, 36); });
      });
      memo.index = -1;
    }
    for (let i = memo.index + 1; i <= index; i += 1) {
      (replay.frames[i].changes || []).forEach(function (change) {
        memo.grid[change[0]][change[1]] = change[2];
      });
    }
    memo.index = index;
    return memo.grid;
  }

  // The first column shown: Mario a little left of the middle, the window inside the level.
  function cameraLeft(frame, columns) {
    const wanted = frame.mario[0] / CELL - COLUMNS * 0.4;
    return Math.max(0, Math.min(columns - COLUMNS, wanted));
  }

  function box(ctx, x, y, width, height, fill, letter) {
    ctx.fillStyle = fill;
    ctx.strokeStyle = "#111111";
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.rect(x, y, width, height);
    ctx.fill();
    ctx.stroke();
    ctx.fillStyle = "#ffffff";
    ctx.font = "bold " + Math.round(CELL * SCALE * 0.5) + "px sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.fillText(letter, x + width / 2, y + height / 2);
  }

  function drawCells(ctx, grid, left) {
    const size = CELL * SCALE;
    ctx.fillStyle = SKY;
    ctx.fillRect(0, HUD, COLUMNS * size, ROWS * size);
    const first = Math.floor(left);
    for (let cx = first; cx <= first + COLUMNS && cx < grid.length; cx += 1) {
      for (let cy = 0; cy < ROWS; cy += 1) {
        const kind = grid[cx][cy];
        const x = (cx - left) * size;
        const y = HUD + cy * size;
        if (kind === COIN) {
          ctx.beginPath();
          ctx.arc(x + size / 2, y + size / 2, size * 0.28, 0, 2 * Math.PI);
          ctx.fillStyle = "#f2c200";
          ctx.fill();
        } else if (CELL_COLOURS[kind]) {
          ctx.fillStyle = CELL_COLOURS[kind];
          ctx.fillRect(x, y, size, size);
          ctx.strokeStyle = "rgba(0, 0, 0, 0.2)";
          ctx.strokeRect(x, y, size, size);
          if (QUESTION[kind]) {
            ctx.fillStyle = "#1a1a1a";
            ctx.font = Math.round(size * 0.6) + "px sans-serif";
            ctx.textAlign = "center";
            ctx.textBaseline = "middle";
            ctx.fillText("?", x + size / 2, y + size / 2);
          }
        }
      }
    }
  }

  function drawBodies(ctx, frame, left) {
    const offset = left * CELL;
    function screen(x, y) { return [(x - offset) * SCALE, HUD + y * SCALE]; }
    frame.enemies.forEach(function (enemy) {
      const size = ENEMY_SIZES[enemy[0]];
      const at = screen(enemy[1] - size[0] / 2, enemy[2] - size[1]);
      box(ctx, at[0], at[1], size[0] * SCALE, size[1] * SCALE, ENEMY_COLOURS[enemy[0]], enemy[0][0].toUpperCase());
    });
    (frame.fireballs || []).forEach(function (ball) {
      const at = screen(ball[0], ball[1] - 4);
      ctx.beginPath();
      ctx.arc(at[0], at[1], 4 * SCALE, 0, 2 * Math.PI);
      ctx.fillStyle = "#E69F00";
      ctx.fill();
    });
    const width = 13;
    const at = screen(frame.mario[0] - width / 2, frame.mario[1] - frame.height);
    box(ctx, at[0], at[1], width * SCALE, frame.height * SCALE, MODE_COLOURS[frame.mode], "M");
  }

  function drawHud(ctx, frame) {
    ctx.fillStyle = "#1a1a1a";
    ctx.fillRect(0, 0, COLUMNS * CELL * SCALE, HUD);
    ctx.fillStyle = "#ffffff";
    ctx.font = "bold 14px sans-serif";
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    const column = Math.floor(frame.mario[0] / CELL);
    ctx.fillText("Bonus " + frame.bonus + "   Tick " + frame.t + "   Column " + column + " of 255   " +
      frame.mode + " Mario", 10, HUD / 2);
  }

  function draw(ctx, geo, frame, replay, index) {
    const grid = cellsAt(replay, index);
    const left = cameraLeft(frame, grid.length);
    drawCells(ctx, grid, left);
    drawBodies(ctx, frame, left);
    drawHud(ctx, frame);
  }

  function describe(frame) {
    if (frame.action == null) return "Start: a new level; Mario is " + frame.mode + ".";
    let words = "Action: " + frame.action + ". ";
    if (frame.reward > 0) words += "Bonus +" + frame.reward + ". ";
    else if (frame.reward < 0) words += "Bonus " + frame.reward + ". ";
    return words + "Total " + frame.bonus + ".";
  }

  const api = { geometry: geometry, draw: draw, describe: describe, frameMs: 1000 / 15, unit: "Tick ", cellsAt: cellsAt };
  root.SasslabReplayDomains = root.SasslabReplayDomains || {};
  root.SasslabReplayDomains["mario-v1"] = api;
  if (typeof module === "object" && module.exports) module.exports = api; // node's tests
})(typeof window !== "undefined" ? window : globalThis);
