"""The class benchmark's model of the page (tests/support/page_model.py), on drags worked by hand.

The model is checked against Chromium in ``test_frame_cache_browser.py``; these cases pin down what it
says for drags simple enough to count by hand.
"""

from __future__ import annotations

import pytest
from support import page_model

# a slider 0.0 .. 1.0 by 0.1, like a course slider
CONTROL = {"value": 0.5, "min": 0.0, "max": 1.0, "step": 0.1, "base": 0}


def _key(value: float) -> str:
    return page_model.key_of([dict(CONTROL, value=value)], ["range"])


def _held(*values: float) -> dict[str, int]:
    return {_key(v): 30_000 for v in values}


def test_keys_are_the_places_on_the_grid_as_figure_js_spells_them():
    assert _key(0.0) == "[0]" and _key(0.3) == "[3]" and _key(1.0) == "[10]"
    assert _key(0.35) is None  # off the grid: only the kernel draws it
    assert page_model.key_of([{"value": True}, {"index": 2}], ["bool", "choice"]) == "[true,2]"


def test_a_drag_over_held_values_sends_one_message_in_250_ms_and_the_end_at_once():
    sent = []
    frames = page_model.Frames(held=_held(*[i / 10 for i in range(11)]))
    page = page_model.Page(
        [CONTROL], ["range"], 0, lambda v: sent.append(v) or f"m{len(sent)}", frames=frames
    )
    times = [0.05 * i for i in range(10)]  # 10 steps, 50 ms apart: 0.6 .. 1.0, then back
    values = [0.6, 0.7, 0.8, 0.9, 1.0, 0.9, 0.8, 0.7, 0.6, 0.5]
    for t, value in zip(times, values, strict=True):
        page.tick(t)
        assert page.move(t, value)  # every step painted by the page
        page.idle(f"m{len(sent)}")  # the kernel answers at once
    page.tick(0.5)
    page.move(0.5, 0.5, final=True)  # the release
    # the first on the next turn (slider.js's setTimeout of 0 ms: at 0.05 s), the next 250 ms after it
    # (0.3 s: the hand is at 0.9), then the release
    assert sent == [0.6, 0.9, 0.5] and page.painted == 10 and page.updates == 3


def test_a_value_the_page_lacks_goes_at_once_but_waits_for_the_one_in_flight():
    sent = []
    page = page_model.Page([CONTROL], ["range"], 0, lambda v: sent.append(v) or f"m{len(sent)}")
    assert not page.move(0.0, 0.6) and sent == [0.6]
    assert not page.move(0.05, 0.7) and not page.move(0.1, 0.8)
    assert sent == [0.6]  # one update in flight: the later values wait, the latest wins
    page.idle("m1")
    assert sent == [0.6, 0.8]


def test_the_page_keeps_its_frames_within_the_budget_and_the_one_on_show():
    frames = page_model.Frames(budget=100)
    for key in "abc":
        frames.store(key, 40)
    assert frames.keys() == ["b", "c"] and frames.bytes == 80
    frames.show("b")  # now c was shown longest ago, but it is on show: b goes
    frames.store("d", 40, keep=("c",))
    assert frames.keys() == ["c", "d"] and frames.bytes == 80
    with pytest.raises(ValueError, match="budget"):
        page_model.Frames(budget=-1)


def test_predict_counts_a_drag_past_the_held_frames():
    script = [page_model.Step(0.05 * i, round(0.5 + 0.1 * i, 10)) for i in range(6)]
    script.append(page_model.Step(0.3, 1.0, final=True))
    held = _held(0.5, 0.6, 0.7)
    kernel = page_model.Kernel(render=0.01, precompute=0)
    predicted = page_model.predict(script, [CONTROL], ["range"], 0, held=held, kernel=kernel)
    # 0.6 goes at once (the first), 0.7 is held; 0.8, 0.9, 1.0 are not on the page: each at once
    assert [round(v, 1) for _, v in predicted.sent] == [0.6, 0.8, 0.9, 1.0]
    assert predicted.frames == 3 and predicted.painted == 2
    with pytest.raises(ValueError, match="script"):
        page_model.predict([], [CONTROL], ["range"], 0)


def test_predict_renders_the_rest_of_the_range_ahead_while_the_page_has_room():
    script = [page_model.Step(0.0, 0.6, final=True)]  # one key step from 0.5, the page holding 0.5 only
    # the nearest 2 on each side of 0.6 in any case (0.7, 0.5 held, 0.8, 0.4), then the rest while room
    kernel = page_model.Kernel(render=0.01, precompute=2, frame_bytes=30_000)
    roomy = page_model.predict(script, [CONTROL], ["range"], 0, held=_held(0.5), kernel=kernel)
    assert sorted(key for _, key in roomy.received) == sorted(_key(v / 10) for v in range(11) if v != 5)
    # room for 5 frames: 0.6 (live), 0.7, 0.8, 0.4 (the nearest, drawn anyway), then none: the page is full
    tight = page_model.predict(
        script, [CONTROL], ["range"], 0, held=_held(0.5), budget=150_000, kernel=kernel
    )
    assert [key for _, key in tight.received] == [_key(0.6), _key(0.7), _key(0.8), _key(0.4)]
