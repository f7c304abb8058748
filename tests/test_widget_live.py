"""The live view (``widgets.live``): synchronous from Python, coalesced from the browser, frames rendered
ahead that equal the frames rendered live, the controls made from the declarations, and the PNG encoder."""

from __future__ import annotations

import asyncio

import ipywidgets
import numpy as np
import pytest
from support.widget_helpers import Counter, from_browser, make, pixels, settle, sliders

from lecture12 import plots, widgets
from lecture12.widgets import FACTORIES, controls
from lecture12.widgets.ahead import plan, plan_near
from lecture12.widgets.binding import control_for
from lecture12.widgets.frames import FrameCache, PageFrames, Rendered
from lecture12.widgets.params import (
    checkbox,
    choice,
    int_slider,
    log_slider,
    neighbours,
    slider,
    value_grid,
)


def test_a_python_change_refreshes_synchronously():
    widget = widgets.p_gain()
    count = Counter(widget)
    for k in (0.5, 1.5, 2.5):
        widget.controls["k"].value = k
        assert f"k = {k:.2f}" in widget.status_text
    assert count.updates == 3
    assert count.images == 3


def test_a_browser_burst_renders_once_with_the_final_value():
    widget = widgets.p_gain()
    count = Counter(widget)
    values = [round(0.1 + 0.1 * i, 10) for i in range(1, 51) if 0.1 + 0.1 * i <= 5.0]
    values += [2.0] * (50 - len(values))

    async def burst():
        for value in values:
            from_browser(widget.controls["k"], value)
        assert count.images == 0  # nothing rendered inside the message handlers
        await settle(widget)

    asyncio.run(burst())
    assert len(values) == 50
    assert count.images == 1
    assert "k = 2.00" in widget.status_text
    reference = widgets.p_gain()
    reference.controls["k"].value = 2.0
    np.testing.assert_array_equal(pixels(widget.png), pixels(reference.png))
    # the rendering ahead is bounded: one live frame, each other step of the slider once, one resync
    assert count.updates <= 2 + len(value_grid(widget.scene.params["k"])) - 1


def test_a_drag_spread_over_loop_turns_never_falls_behind():
    widget = widgets.p_gain()
    count = Counter(widget)

    async def drag():
        for i in range(50):
            from_browser(widget.controls["k"], round(0.2 + 0.09 * i, 10))
            if i % 10 == 9:
                await asyncio.sleep(0)  # the kernel gets a turn every tenth message
        await settle(widget)

    asyncio.run(drag())
    assert count.images <= 5
    assert f"k = {round(0.2 + 0.09 * 49, 10):.2f}" in widget.status_text


def test_flush_runs_the_scheduled_refresh_now():
    widget = widgets.p_gain()

    async def step():
        from_browser(widget.controls["k"], 3.0)
        assert "k = 0.80" in widget.status_text
        widget.flush()
        assert "k = 3.00" in widget.status_text
        widget.flush()  # nothing pending: a no-op

    asyncio.run(step())


def test_the_next_slider_step_is_rendered_ahead():
    widget = widgets.p_gain()
    count = Counter(widget)

    async def steps():
        from_browser(widget.controls["k"], 1.0)
        await settle(widget)
        before = count.updates
        from_browser(widget.controls["k"], float(np.nextafter(1.1, 2.0)))  # a browser's float arithmetic
        widget.flush()
        assert count.updates == before  # shown from the frames rendered ahead
        assert "k = 1.10" in widget.status_text
        await settle(widget)

    asyncio.run(steps())
    # after the hand stops, the artists again match the controls
    assert widget.scene.line.get_ydata()[50] == pytest.approx(np.exp(-1.1 * 1.0), rel=1e-6)


@pytest.mark.slow
def test_a_warm_drag_runs_no_update_until_the_hand_rests():
    """Frames from the cache move the image only; when the hand rests, the artists follow, once."""
    widget = widgets.p_gain()
    grid = [round(0.5 + 0.1 * i, 10) for i in range(8)]

    async def sweep():
        for k in grid:  # the first sweep renders (live or ahead) and fills the cache
            from_browser(widget.controls["k"], k)
            await settle(widget)

    asyncio.run(sweep())
    count = Counter(widget)

    async def drag_back():
        for k in reversed(grid[:-1]):
            from_browser(widget.controls["k"], k)
            await asyncio.sleep(0)  # one turn of the loop between two slider messages, as in a drag
            assert f"k = {k:.2f}" in widget.status_text  # the image and its status follow the hand
            assert count.updates == 0  # every step a cache hit: no simulation, no artist update
        await settle(widget)

    asyncio.run(drag_back())
    assert count.updates == 1  # the hand rested: the artists were brought to the controls, once
    assert widget.scene.line.get_ydata()[50] == pytest.approx(np.exp(-0.5 * 1.0), rel=1e-6)
    np.testing.assert_array_equal(pixels(widget.render()), pixels(widget.png))
    assert count.updates == 1


@pytest.mark.slow
def test_rendering_ahead_draws_the_whole_range_while_the_page_has_room():
    """The nearest steps always; the rest of the slider's range only while the page's budget has room."""
    grid = value_grid(widgets.p_gain().scene.params["k"])

    def drawn_ahead(budget: int) -> set:
        widget = widgets.p_gain()
        widget.image.budget = budget

        async def step():
            from_browser(widget.controls["k"], 2.0)
            await settle(widget)

        asyncio.run(step())
        return {values["k"] for values, _png in widget.held_frames()} - {0.8, 2.0}

    everything = drawn_ahead(8 * 2**20)
    assert everything == set(grid) - {0.8, 2.0}  # 50 frames of about 23 kB: all fit 8 MiB
    nearest = set(neighbours(slider("k", 2.0, 0.1, 5.0, 0.1), 2.0, widgets.p_gain().precompute))
    some = drawn_ahead(400_000)  # room for about 17 frames
    assert nearest - {0.8} <= some < everything
    assert len(some) < 20
    assert drawn_ahead(1) >= nearest - {0.8}  # no room at all: still the nearest


def test_rendering_ahead_can_be_turned_off():
    widget = widgets.p_gain()
    widget.precompute = 0
    count = Counter(widget)

    async def step():
        from_browser(widget.controls["k"], 1.0)
        await settle(widget)

    asyncio.run(step())
    assert count.updates == 1


@pytest.mark.parametrize("name", list(FACTORIES))
@pytest.mark.slow
def test_a_frame_rendered_ahead_equals_the_frame_rendered_live(name):
    """The contract the frame cache relies on: the figure is a function of the control values."""
    widget = make(name)
    if widget.precompute == 0:
        pytest.skip(f"{name} renders nothing ahead")
    names = sliders(widget)
    if not names:
        pytest.skip(f"{name} has no slider")
    control_name = widget.main_parameter if widget.main_parameter in names else names[0]
    control = widget.controls[control_name]

    target = neighbours(widget.scene.params[control_name], control.value, 1)[0]

    async def move():
        from_browser(control, target)  # a slider step from the browser: its neighbours are rendered ahead
        await settle(widget)

    asyncio.run(move())
    held = widget.held_frames()
    assert len(held) > 2, "nothing was rendered ahead"
    # the nearest steps and the far ends of the range (held oldest first), not every one: a fresh view each
    for values, png in held[:4] + held[-3:]:
        fresh = getattr(widgets, name)()
        for param, value in values.items():
            fresh.controls[param].value = value  # each refreshes synchronously; the last one counts
        np.testing.assert_array_equal(pixels(png), pixels(fresh.png), err_msg=f"{name} at {values}")


def test_png_bytes_is_lossless():
    widget = widgets.p_gain()
    rgb = np.asarray(widget.figure.canvas.buffer_rgba())[:, :, :3]
    np.testing.assert_array_equal(pixels(plots.png_bytes(widget.figure)), rgb)
    np.testing.assert_array_equal(pixels(plots.png_bytes(widget.figure, compress_level=0)), rgb)
    with pytest.raises(ValueError, match="compress_level"):
        plots.png_bytes(widget.figure, compress_level=12)


def test_control_for_makes_each_kind_of_control_from_its_declaration():
    made = control_for(slider("Gain k", 0.8, 0.1, 5.0, 0.1, readout=".2f"))
    assert isinstance(made, controls.Slider)  # labelled: ipywidgets' own slider has no accessible name
    assert (made.value, made.min, made.max, made.step) == (0.8, 0.1, 5.0, 0.1)
    assert made.description == "Gain k" and made.readout_format == ".2f"
    made = control_for(int_slider("horizon N", 10, 1, 30))
    assert isinstance(made, controls.IntSlider) and (made.value, made.min, made.max) == (10, 1, 30)
    made = control_for(log_slider("Q/R ratio", 2.0, -2.0, 2.0, 0.05))
    assert isinstance(made, controls.LogSlider)
    assert (made.base, made.min, made.max) == (10.0, -2.0, 2.0) and made.value == pytest.approx(2.0)
    made = control_for(checkbox("feedback on", True))
    assert isinstance(made, ipywidgets.Checkbox) and made.value is True and made.description == "feedback on"
    made = control_for(choice("Model", [("single", "s"), ("double", "d")], "d"))
    assert (
        isinstance(made, ipywidgets.ToggleButtons)
        and made.value == "d"
        and made.options == (("single", "s"), ("double", "d"))
    )


def test_a_view_is_built_from_its_scenes_declarations():
    widget = widgets.pid_cart()
    for name, param in widget.scene.params.items():
        control = widget.controls[name]
        assert (control.description, control.value) == (param.label, param.default)
        assert (control.min, control.max, control.step) == (param.min, param.max, param.step)


def test_only_a_change_from_the_browser_is_scheduled():
    """ipywidgets applies a browser message through ``set_state``; a value set in Python does not."""
    widget = widgets.p_gain()
    control = widget.controls["k"]

    async def both():
        control.value = 1.0  # from Python: shown at once
        assert "k = 1.00" in widget.status_text and not widget.pending
        from_browser(control, 2.0)  # from the browser: scheduled
        assert widget.pending and "k = 1.00" in widget.status_text
        assert not control.from_browser  # only while the message is applied
        await settle(widget)
        assert "k = 2.00" in widget.status_text

    asyncio.run(both())


def test_the_live_region_and_the_alt_text_are_sent_with_the_image():
    widget = widgets.p_gain()
    messages = []
    widget.image.observe(lambda change: messages.append(change["name"]), names=["value", "alt", "status"])
    widget.controls["k"].value = 2.0
    assert sorted(messages) == ["alt", "status", "value"]
    assert widget.image.status == widget.status_text and "k = 2.00" in widget.image.status
    assert widget.image.alt == widget.scene.describe(widget.values, widget.status_text)
    assert "Gain k = 2" in widget.image.alt
    assert "lecture12-interactive" in widget.view._dom_classes


@pytest.mark.slow
def test_reading_the_scene_or_the_figure_runs_no_update():
    """The getters have no side effects: during a drag they hand out the scene as it is."""
    widget = widgets.p_gain()

    async def sweep_and_come_back():
        for k in (1.0, 1.1, 1.2):
            from_browser(widget.controls["k"], k)
            await settle(widget)
        count = Counter(widget)
        from_browser(widget.controls["k"], 1.0)  # a cache hit: the picture moves, the artists stay
        widget.flush()
        assert widget.scene is widget.scene and widget.figure is widget.scene.figure
        assert count.updates == 0
        await settle(widget)
        assert count.updates == 1

    asyncio.run(sweep_and_come_back())


def test_an_error_met_while_rendering_ahead_is_shown_with_its_values():
    widget = widgets.p_gain()
    update = widget.scene.update

    def broken_above_one(**values):
        if values["k"] > 1.05:
            raise FloatingPointError("the simulation blew up")
        return update(**values)

    widget.scene.update = broken_above_one

    async def step():
        from_browser(widget.controls["k"], 1.0)
        await settle(widget)

    asyncio.run(step())
    gain = widget.scene.params["k"]
    assert widget.status_text.startswith(f"error while drawing ahead at {gain.label} = {gain.format(1.1)}:")
    assert "FloatingPointError: the simulation blew up" in widget.status_text
    assert "traceback" in widget.status.value and "broken_above_one" in widget.status.value
    assert widget.image.status == widget.status_text  # said in the live region too


@pytest.mark.slow
def test_an_error_met_bringing_the_artists_back_is_shown():
    widget = widgets.p_gain()

    async def drag():
        for k in (1.0, 1.1):
            from_browser(widget.controls["k"], k)
            await settle(widget)

        def broken(**values):
            raise RuntimeError("update failed the second time")

        widget.scene.update = broken
        from_browser(widget.controls["k"], 1.0)  # shown from the cache; the artists are at 1.1
        await settle(widget)

    asyncio.run(drag())
    assert widget.status_text == "error: RuntimeError: update failed the second time"
    assert "update failed the second time" in widget.status.value


def test_the_kernel_keeps_frames_least_recently_used_first_out():
    cache = FrameCache(2)
    frames = {key: Rendered({"k": i}, b"png%d" % i, f"status {i}", f"alt {i}") for i, key in enumerate("abc")}
    cache.put("a", frames["a"])
    cache.put("b", frames["b"])
    assert cache.get("a") is frames["a"]  # a is now the most recently used
    cache.put("c", frames["c"])
    assert "b" not in cache and "a" in cache and "c" in cache and len(cache) == 2
    assert [frame.values for frame in cache.frames()] == [{"k": 0}, {"k": 2}]
    nothing = FrameCache(0)
    nothing.put("a", frames["a"])
    assert len(nothing) == 0
    with pytest.raises(ValueError, match="size: expected a whole number of frames"):
        FrameCache(-1)


def test_the_kernel_drops_the_frames_the_page_drops():
    page = PageFrames()
    page.sent("a", 40, budget=100)
    page.sent("b", 40, budget=100)
    assert page.shown("a")  # shown again: b is now the one shown longest ago
    page.sent("c", 40, budget=100)
    assert "b" not in page and "a" in page and "c" in page and page.bytes == 80
    page.sent("huge", 500, budget=100)  # the newest stays, even over the budget
    assert "huge" in page and page.bytes == 500
    page.forget("huge")
    assert not page.shown("huge")


def test_render_ahead_plans_the_control_that_moved_only():
    params = {"a": slider("a", 1.0, 0.0, 2.0, 0.5), "b": slider("b", 1.0, 0.0, 2.0, 0.5)}
    planned = plan(params, {"a": 1.0, "b": 1.0}, 3, moved="b")
    assert planned == [{"a": 1.0, "b": b} for b in (1.5, 0.5, 2.0, 0.0)]
    # the page just opened: along each control
    assert plan(params, {"a": 1.0, "b": 1.0}, 1) == [
        {"a": 1.5, "b": 1.0},
        {"a": 0.5, "b": 1.0},
        {"a": 1.0, "b": 1.5},
        {"a": 1.0, "b": 0.5},
    ]
    with pytest.raises(ValueError, match="moved: expected one of"):
        plan(params, {"a": 1.0, "b": 1.0}, 3, moved="c")
    with pytest.raises(ValueError, match="count: expected a number of steps"):
        plan(params, {"a": 1.0, "b": 1.0}, -1)


def test_render_ahead_plans_whole_ranges_nearest_first():
    params = {"a": slider("a", 0.5, 0.0, 2.0, 0.5), "b": int_slider("b", 3, 0, 3), "on": checkbox("on", True)}
    whole = plan(params, {"a": 0.5, "b": 3, "on": True}, None)
    # every other step of each slider once, each control's step at distance d before any at d + 1
    assert whole == [
        {"a": 1.0, "b": 3, "on": True},
        {"a": 0.0, "b": 3, "on": True},
        {"a": 0.5, "b": 2, "on": True},
        {"a": 1.5, "b": 3, "on": True},
        {"a": 0.5, "b": 1, "on": True},
        {"a": 2.0, "b": 3, "on": True},
        {"a": 0.5, "b": 0, "on": True},
    ]
    for count in range(4):
        shorter = plan(params, {"a": 0.5, "b": 3, "on": True}, count)
        assert whole[: len(shorter)] == shorter
    assert plan(params, {"a": 0.5, "b": 3, "on": True}, None, moved="a") == [
        {"a": a, "b": 3, "on": True} for a in (1.0, 0.0, 1.5, 2.0)
    ]
    # what the live view queues: the whole plan, and how many of its first values are the nearest steps
    for near in range(5):
        for moved in (None, "a", "b"):
            values = {"a": 0.5, "b": 3, "on": True}
            nearest = plan(params, values, near, moved)
            assert plan_near(params, values, near, moved) == (plan(params, values, None, moved), len(nearest))
            assert plan_near(params, values, near, moved, whole=False) == (nearest, len(nearest))
