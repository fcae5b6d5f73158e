// Mario's drawing for the game player: its size, the level as it changes, the tick in words.
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const mario = require("../../app/static/js/replay-mario.js");

function replayOf(frames) {
  // Two columns of 15 cells: sky (0) above, ground (1) in the last row; a ?-block (7) at (1, 10).
  const column = "0".repeat(14) + "1";
  const withBlock = "0".repeat(10) + "7" + "0".repeat(3) + "1";
  return { domain: "mario-v1", level: { cells: [column, withBlock] }, frames: frames };
}

test("the canvas is 20 columns of 32 pixels, 15 rows and the score line", () => {
  assert.deepEqual([mario.geometry().width, mario.geometry().height], [640, 508]);
});

test("the level's cells change as the frames say, going forward and back", () => {
  const frames = [{ t: 0 }, { t: 1, changes: [[1, 10, 9]] }, { t: 2 }, { t: 3, changes: [[0, 5, 11], [1, 10, 4]] }];
  const replay = replayOf(frames);
  assert.equal(mario.cellsAt(replay, 0)[1][10], 7);
  assert.equal(mario.cellsAt(replay, 2)[1][10], 9, "the bumped block is used");
  assert.deepEqual([mario.cellsAt(replay, 3)[0][5], mario.cellsAt(replay, 3)[1][10]], [11, 4]);
  assert.equal(mario.cellsAt(replay, 1)[0][5], 0, "stepping back undoes the later changes");
  assert.equal(mario.cellsAt(replay, 0)[1][10], 7);
  assert.equal(mario.cellsAt(replay, 3)[0][14], 1);
});

test("a tick says the action and the bonus it earned", () => {
  assert.equal(mario.describe({ t: 0, action: null, mode: "big" }), "Start: a new level; Mario is big.");
  assert.equal(mario.describe({ t: 5, action: "RIGHT+JUMP", reward: 16, bonus: 32 }), "Action: RIGHT+JUMP. Bonus +16. Total 32.");
  assert.equal(mario.describe({ t: 6, action: "LEFT", reward: -42, bonus: -10 }), "Action: LEFT. Bonus -42. Total -10.");
  assert.equal(mario.describe({ t: 7, action: "NOTHING", reward: 0, bonus: 0 }), "Action: NOTHING. Total 0.");
});
