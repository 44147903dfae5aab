"""Refactoring must not change what the planners compute: every bundled scenario's plan file
(apart from timings) matches the digest stored in tests/fixtures/plan_digests.json."""

import json

import pytest

from plan_digest import FIXTURE, cases, mismatches, plan_digest

EXPECTED = json.loads(FIXTURE.read_text(encoding="utf-8"))


@pytest.mark.parametrize("scenario_file,method", cases())
def test_plan_file_unchanged(scenario_file, method):
    key = f"{scenario_file}:{method}"
    assert key in EXPECTED, f"no stored digest for {key}: run python tests/plan_digest.py"
    diff = mismatches(EXPECTED[key], plan_digest(scenario_file, method))
    assert not diff, f"{key}: {len(diff)} differences, first: " + "; ".join(diff[:5])


def test_digest_notices_a_moved_configuration():
    d = EXPECTED["planar3r_scattered.toml:surface"]
    moved = json.loads(json.dumps(d))
    moved["surface"]["paths"]["sums"][3] += 1e-6
    assert mismatches(d, moved) and not mismatches(d, json.loads(json.dumps(d)))


def test_digest_tolerates_a_few_more_states_checked_but_not_a_changed_count():
    d = EXPECTED["pa10_down.toml:surface"]
    changed = json.loads(json.dumps(d))
    changed["stats"]["states_checked"] += 4  # what another machine's float ties gave
    assert not mismatches(d, changed)
    changed["stats"]["states_checked"] += d["stats"]["states_checked"] // 100
    assert mismatches(d, changed)
    small = json.loads(json.dumps(d))
    small["stats"]["windows_tried"] += 1  # small counts are exact
    assert mismatches(d, small)
