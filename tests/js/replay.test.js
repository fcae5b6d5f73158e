// The game player's words and geometry (the drawing itself needs a browser).
// Run: npm test (node's own test runner; no packages needed).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const { describeMove, outcomeText, geometry } = require("../../app/static/js/replay.js");

test("the canvas has the size of the tutorials' SVG pictures", () => {
  // tests/app/tutorials/test_svg.py pins the SVGs to the same sizes.
  assert.deepEqual([geometry("soccer-v1").width, geometry("soccer-v1").height], [496, 408]);
  assert.deepEqual([geometry("pursuit-v1").width, geometry("pursuit-v1").height], [536, 536]);
});

test("a soccer move says both moves, who went first and the reward", () => {
  const start = { t: 0, me: [1, 4], opp: [6, 3], ball: "opp", action: null, reward: 0 };
  assert.match(describeMove("soccer-v1", start), /the opponent has the ball/);
  const goal = { t: 9, me: [7, 3], opp: [5, 5], ball: "me", action: "RIGHT", opp_action: "UP", first: "me", reward: 1 };
  assert.equal(describeMove("soccer-v1", goal), "You: right, opponent: up (you moved first). You scored: reward +1.");
});

test("a pursuit step says every move and the capture", () => {
  const caught = { t: 4, predators: [[3, 3], [9, 9]], prey: [3, 3], actions: ["LEFT", "STAY"], prey_action: "UP", caught_by: 1, reward: 1 };
  assert.match(describeMove("pursuit-v1", caught), /^Prey: up; predator 1: left, predator 2: stay\. Predator 1 caught/);
});

test("a truncated replay says how much it shows", () => {
  const frames = [{ t: 0 }, { t: 1 }, { t: 2 }];
  assert.equal(outcomeText({ outcome: "the prey got away", frames, truncated: false, moves: 5000 }),
    "Result: the prey got away.");
  assert.match(outcomeText({ outcome: "x", frames, truncated: true, moves: 5000 }), /first 2 of 5000/);
});
