"""Difficulty-0 level generation for Mario (MARIO.md, "An episode")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.rl.domains.mario import level as lv

SEEDS = range(600)
seeds = st.integers(0, 999_999)


@pytest.fixture(scope="module")
def levels() -> list[lv.Level]:
    return [lv.generate_level(seed) for seed in SEEDS]


def test_splitmix64_matches_the_reference_sequence():
    # The first outputs of splitmix64 seeded with 0 (Vigna's reference implementation).
    gen = lv.Generator(0)
    assert [lv.next_word(gen) for _ in range(3)] == [
        0xE220A8397B1DCDAF,
        0x6E789E6AA1B965F4,
        0x06C45D188009454F,
    ]


@given(st.integers(0, 2**64 - 1), st.integers(1, 1000))
def test_below_stays_in_range(seed, n):
    gen = lv.Generator(seed)
    assert all(0 <= lv.below(gen, n) < n for _ in range(20))


def test_below_is_roughly_uniform():
    gen = lv.Generator(42)
    counts = np.bincount([lv.below(gen, 11) for _ in range(22_000)], minlength=11)
    assert counts.min() > 1800 and counts.max() < 2200


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_the_same_seed_gives_the_same_level(seed):
    a, b = lv.generate_level(seed), lv.generate_level(seed)
    assert np.array_equal(a.cells, b.cells) and np.array_equal(a.spawns, b.spawns) and a.zones == b.zones


def test_different_seeds_give_different_levels(levels):
    distinct = {lv_.cells.tobytes() for lv_ in levels}
    assert len(distinct) == len(levels)


def test_level_shape_and_types(levels):
    for level in levels[:20]:
        assert level.cells.shape == (lv.LEVEL_LENGTH, lv.LEVEL_HEIGHT) == (256, 15)
        assert level.cells.dtype == np.uint8 and level.spawns.dtype == np.int16
        assert level.spawns.ndim == 2 and level.spawns.shape[1] == 3
        assert level.cells.max() < lv.N_CELL_KINDS


def test_no_gaps_ground_under_every_column(levels):
    for level in levels:
        assert (level.cells[:, lv.LEVEL_HEIGHT - 1] == lv.GROUND).all()
        # Ground is solid from the floor down: 1 to 4 rows in every column.
        for column in level.cells:
            ground = np.flatnonzero(column == lv.GROUND)
            assert 1 <= len(ground) <= 4 and ground[0] == lv.LEVEL_HEIGHT - len(ground)


def test_zones_tile_the_level_from_an_initial_to_a_final_straight(levels):
    for level in levels:
        starts = [start for _, start, _ in level.zones]
        ends = [start + length for _, start, length in level.zones]
        assert starts[0] == 0 and starts[1:] == ends[:-1] and ends[-1] == lv.LEVEL_LENGTH
        first, last = level.zones[0], level.zones[-1]
        assert first[0] == last[0] == lv.STRAIGHT
        assert 10 <= first[2] <= 14 and 40 <= last[2] <= lv.FINAL_STRAIGHT
        assert lv.EXIT_COLUMN == lv.LEVEL_LENGTH - 1 == 255


def test_the_start_and_the_final_straight_are_clear(levels):
    for level in levels:
        _, final_start, _ = level.zones[-1]
        floor = lv.LEVEL_HEIGHT - np.count_nonzero(level.cells[final_start] == lv.GROUND)
        assert (level.cells[final_start:, :floor] == lv.EMPTY).all()
        assert (level.cells[final_start:, floor:] == lv.GROUND).all()
        assert level.start_floor == lv.LEVEL_HEIGHT - np.count_nonzero(level.cells[2] == lv.GROUND)
        assert (level.cells[: level.zones[0][2], : level.start_floor] == lv.EMPTY).all()


def test_zone_odds_are_20_1_2(levels):
    kinds = np.array([kind for level in levels for kind, _, _ in level.zones[1:-1]])
    shares = np.bincount(kinds, minlength=3) / len(kinds)
    assert len(kinds) > 10_000
    assert shares == pytest.approx(np.array([20, 1, 2]) / 23, abs=0.01)


def tube_lefts(level: lv.Level) -> list[tuple[int, int]]:
    """(column, top row) of every tube's left column."""
    tubes = []
    for x in range(lv.LEVEL_LENGTH):
        rows = np.flatnonzero(level.cells[x] == lv.TUBE)
        if len(rows) and (x == 0 or not (level.cells[x - 1] == lv.TUBE).any()):
            tubes.append((x, int(rows[0])))
    return tubes


def test_tubes_are_2_wide_2_to_4_high_and_stand_on_the_ground(levels):
    heights = set()
    for level in levels:
        for x, top in tube_lefts(level):
            for column in (x, x + 1):
                rows = np.flatnonzero(level.cells[column] == lv.TUBE)
                assert rows[0] == top and level.cells[column, rows[-1] + 1] == lv.GROUND
                heights.add(len(rows))
            assert not (level.cells[x + 2] == lv.TUBE).any()
    assert heights == {2, 3, 4}


def test_flowers_sit_on_one_tube_in_11(levels):
    tubes = flowers = 0
    for level in levels:
        lefts = set(tube_lefts(level))
        tubes += len(lefts)
        for kind, column, row in level.spawns.tolist():
            if kind == lv.FLOWER:
                flowers += 1
                assert (column, row) in lefts
    assert tubes > 1000
    assert flowers / tubes == pytest.approx(1 / 11, abs=0.025)


def test_goombas_stand_at_zone_starts_or_on_hill_tops(levels):
    at_starts = on_hills = 0
    for level in levels:
        starts = {start for _, start, _ in level.zones[1:-1]}
        seen: set[int] = set()
        for kind, column, row in level.spawns.tolist():
            if kind != lv.GOOMBA:
                continue
            below = level.cells[column, row + 1]
            assert level.cells[column, row] == lv.EMPTY or below == lv.HILL_TOP
            if below == lv.HILL_TOP:
                on_hills += 1
            else:
                assert column in starts and column not in seen and below == lv.GROUND
                seen.add(column)
                at_starts += 1
    zones = sum(len(level.zones) - 2 for level in levels)
    assert at_starts / zones == pytest.approx(1 / lv.GOOMBA_ODDS, abs=0.02)
    assert on_hills > 0


def test_hills_are_platforms_over_passable_bodies(levels):
    hills = 0
    for level in levels:
        for kind, start, length in level.zones:
            if kind != lv.HILLS:
                continue
            block = level.cells[start : start + length]
            tops = np.argwhere(block == lv.HILL_TOP)
            hills += len(tops) > 0
            for x, y in tops:
                under = block[x, y + 1 :]
                assert set(under.tolist()) <= {lv.HILL_BODY, lv.HILL_TOP, lv.GROUND}
    assert hills > 10


def test_straights_carry_coins_and_hiding_blocks(levels):
    counts = np.bincount(np.concatenate([level.cells.ravel() for level in levels]), minlength=lv.N_CELL_KINDS)
    for kind in (lv.COIN, lv.BRICK, lv.BRICK_COIN, lv.BRICK_POWER, lv.QUESTION_COIN, lv.QUESTION_POWER):
        assert counts[kind] > 100
    assert counts[lv.USED_BLOCK] == 0
    # Blocks are four rows above their straight's floor, coins two.
    for level in levels[:50]:
        for kind, start, length in level.zones:
            if kind != lv.STRAIGHT:
                continue
            floor = lv.LEVEL_HEIGHT - np.count_nonzero(level.cells[start] == lv.GROUND)
            block = level.cells[start : start + length]
            assert set(np.flatnonzero((block == lv.COIN).any(axis=0)).tolist()) <= {floor - 2}
            solid_rows = np.flatnonzero(((block >= lv.BRICK) & (block <= lv.QUESTION_POWER)).any(axis=0))
            assert set(solid_rows.tolist()) <= {floor - 4}


def test_zone_kind_of_each_draw():
    assert [lv.zone_kind(d) for d in range(23)] == [lv.STRAIGHT] * 20 + [lv.HILLS] + [lv.TUBES] * 2
    with pytest.raises(ValueError):
        lv.zone_kind(23)
