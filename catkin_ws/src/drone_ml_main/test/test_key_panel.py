"""Key panel driven with a fake publish under a real Tk root (skipped without an X display).

An Xvfb + xdotool integration test of the real window and ROS topic is separate.
"""
import os

import pytest

from drone_ml_main.nodes.start_key_control_panel import PANEL_KEYS, WINDOW_TITLE, KeyPanel


TABLE_2_2_KEYS = ["e", "r", "g", "o", "h", "k", "x", "q", "w", "s", "a", "d", "Up", "Down", "Left", "Right"]


@pytest.fixture
def panel():
    if not os.environ.get("DISPLAY"):
        pytest.skip("no X display ($DISPLAY unset): the Tk panel needs one (run under xvfb-run)")
    tk = pytest.importorskip("tkinter")
    try:
        root = tk.Tk()
    except tk.TclError as exc:
        pytest.skip(f"cannot open the X display {os.environ['DISPLAY']!r}: {exc}")
    published = []
    key_panel = KeyPanel(root, published.append)
    root.update()
    yield key_panel, published, root
    root.destroy()


def test_title_and_every_key_bound(panel):
    key_panel, _published, root = panel
    assert root.title() == WINDOW_TITLE
    assert sorted(PANEL_KEYS) == sorted(TABLE_2_2_KEYS)
    bound = set(root.bind())
    for key in TABLE_2_2_KEYS:
        # Tk reports letter bindings as the bare letter and the arrows as <Key-Up> etc.
        assert {key, f"<Key-{key}>", f"<KeyPress-{key}>"} & bound, key


@pytest.mark.parametrize("key", [k for k in TABLE_2_2_KEYS if k != "g"])
def test_press_publishes_key_name(panel, key):
    key_panel, published, _root = panel
    key_panel.press(key)
    assert published == [key]
    assert key_panel.status_text == f"sent: {key}"


def test_generated_key_events_reach_the_bindings(panel):
    key_panel, published, root = panel
    root.focus_force()
    root.update()
    for keysym in ["w", "Up", "Left", "q"]:
        root.event_generate(f"<KeyPress-{keysym}>", when="now")
    root.update()
    assert published == ["w", "Up", "Left", "q"]


def test_g_opens_entry_and_publishes_point(panel):
    key_panel, published, root = panel
    key_panel.press("g")
    root.update()
    assert key_panel.entry_visible
    assert published == []
    key_panel.entry.insert(0, "-5 -2 4")
    assert key_panel.submit_point()
    root.update()
    assert published == ["g -5.0 -2.0 4.0"]
    assert not key_panel.entry_visible
    assert key_panel.error_text == ""


@pytest.mark.parametrize("text", ["1 two 3", "1 2", "", "1 2 3 4", "nan 0 0"])
def test_bad_point_shows_error_and_publishes_nothing(panel, text):
    key_panel, published, root = panel
    key_panel.press("g")
    key_panel.entry.insert(0, text)
    assert not key_panel.submit_point()
    root.update()
    assert published == []
    assert key_panel.error_text.startswith("invalid point")
    assert key_panel.entry_visible
    # a corrected entry then goes through
    key_panel.entry.delete(0, "end")
    key_panel.entry.insert(0, "0 0 2")
    assert key_panel.submit_point()
    assert published == ["g 0.0 0.0 2.0"]


def test_keys_typed_in_the_entry_are_not_commands(panel):
    key_panel, published, root = panel
    key_panel.press("g")
    root.update()
    key_panel.entry.focus_force()
    root.update()
    key_panel.entry.event_generate("<KeyPress-w>", when="now")
    root.update()
    assert published == []
    key_panel.entry.event_generate("<Return>", when="now")  # 'w' is not a point
    root.update()
    assert published == []
    assert key_panel.error_text.startswith("invalid point")


def test_publish_failure_is_shown_not_raised(panel):
    _key_panel, _published, root = panel

    def failing(_text):
        raise RuntimeError("publisher closed")

    failing_panel = KeyPanel(root, failing)
    failing_panel.press("w")
    assert "publisher closed" in failing_panel.error_text


def test_unknown_key_rejected(panel):
    key_panel, _published, _root = panel
    with pytest.raises(ValueError):
        key_panel.press("z")
