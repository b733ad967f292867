"""Node ``start_key_control_panel`` (scripts/start_key_control_panel.py): the tkinter key panel of thesis 2.5.

Every key of table 2.2 pressed in the window is published on key_control (std_msgs/String): the letter, or
"Up", "Down", "Left", "Right" for the arrows. 'g' opens an entry box: type "x y z" (local frame, m) and press
Return to publish "g x y z"; invalid input shows an error and publishes nothing; Escape closes the box.

Parameters: none.
Published topics: key_control (std_msgs/String).
Needs an X display ($DISPLAY).
"""
from __future__ import annotations

import tkinter as tk
from typing import Callable, Optional, Tuple

import rospy
from std_msgs.msg import String

from drone_ml_main import protocol
from drone_ml_main.control.key_controls import GOTO_KEY, KEY_DESCRIPTIONS, KeyCommandError, parse_key_command


WINDOW_TITLE = "drone_ml_main key control panel"
# Table 2.2 keys are published under their Tk keysym names, arrows included.
PANEL_KEYS: Tuple[str, ...] = tuple(KEY_DESCRIPTIONS)


class KeyPanel:
    """The key panel inside a Tk root; ``publish`` receives each key_control text (no ROS needed)."""

    def __init__(self, root: tk.Tk, publish: Callable[[str], None]) -> None:
        self._root = root
        self._publish = publish
        root.title(WINDOW_TITLE)

        help_lines = "\n".join(f"{key:>6}  {text}" for key, text in KEY_DESCRIPTIONS.items())
        tk.Label(root, text=help_lines, justify=tk.LEFT, font=("TkFixedFont", 10)).pack(padx=8, pady=4,
                                                                                         anchor=tk.W)
        self._status = tk.Label(root, text="press a key", anchor=tk.W)
        self._status.pack(fill=tk.X, padx=8)

        self._entry_frame = tk.Frame(root)
        tk.Label(self._entry_frame, text="point x y z [m]:").pack(side=tk.LEFT)
        self._entry = tk.Entry(self._entry_frame, width=24)
        self._entry.pack(side=tk.LEFT, fill=tk.X, expand=True)
        self._entry.bind("<Return>", lambda _event: self._on_entry_return())
        self._entry.bind("<KP_Enter>", lambda _event: self._on_entry_return())
        self._entry.bind("<Escape>", lambda _event: self.close_point_entry())
        self._error = tk.Label(root, text="", fg="red", anchor=tk.W)
        self._error.pack(fill=tk.X, padx=8)
        self._entry_visible = False

        for key in PANEL_KEYS:
            root.bind(f"<KeyPress-{key}>", lambda event, k=key: self._on_key_event(event, k))
        root.focus_set()

    # --- introspection for tests and the integrator ------------------------------------------------------

    @property
    def entry(self) -> tk.Entry:
        """The point entry widget."""
        return self._entry

    @property
    def entry_visible(self) -> bool:
        """True while the 'g' point entry is shown."""
        return self._entry_visible

    @property
    def error_text(self) -> str:
        """The current error message ('' when none)."""
        return str(self._error.cget("text"))

    @property
    def status_text(self) -> str:
        """The last published command, or the prompt."""
        return str(self._status.cget("text"))

    # --- behaviour -----------------------------------------------------------------------------------------

    def press(self, key: str) -> None:
        """A press of a table 2.2 key (its keysym); 'g' opens the point entry, the others publish."""
        if key not in KEY_DESCRIPTIONS:
            raise ValueError(f"{key!r} is not a key of table 2.2")
        if key == GOTO_KEY:
            self.open_point_entry()
            return
        self._send(key)

    def open_point_entry(self) -> None:
        """Show the point entry box and give it the keyboard focus."""
        if not self._entry_visible:
            self._entry_frame.pack(fill=tk.X, padx=8, pady=4, before=self._error)
            self._entry_visible = True
        self._error.config(text="")
        self._entry.delete(0, tk.END)
        self._entry.focus_set()

    def close_point_entry(self) -> None:
        """Hide the point entry box and give the focus back to the key bindings."""
        if self._entry_visible:
            self._entry_frame.pack_forget()
            self._entry_visible = False
        self._root.focus_set()

    def submit_point(self, text: Optional[str] = None) -> bool:
        """Validate "x y z" (the entry's text by default) and publish "g x y z"; False and an error label when
        it is not three numbers."""
        raw = self._entry.get() if text is None else text
        try:
            command = parse_key_command(f"{GOTO_KEY} {raw}")
        except KeyCommandError as exc:
            self._error.config(text=f"invalid point {raw.strip()!r}: {exc}")
            return False
        if not self._send(command.to_text()):
            return False
        self._error.config(text="")
        self.close_point_entry()
        return True

    def _send(self, text: str) -> bool:
        try:
            self._publish(text)
        except Exception as exc:  # a publish failure (e.g. node shutting down) must not kill the window
            self._error.config(text=f"could not publish {text!r}: {exc}")
            return False
        self._status.config(text=f"sent: {text}")
        return True

    def _on_key_event(self, event: tk.Event, key: str) -> Optional[str]:
        # Keys typed into the point entry are text, not commands.
        if event.widget is self._entry:
            return None
        self.press(key)
        return "break"

    def _on_entry_return(self) -> str:
        self.submit_point()
        return "break"


def main() -> None:
    """Start the ``start_key_control_panel`` node and its window."""
    rospy.init_node("start_key_control_panel")
    publisher = rospy.Publisher(protocol.KEY_TOPIC, String, queue_size=10)
    root = tk.Tk()
    KeyPanel(root, lambda text: publisher.publish(String(data=text)))

    def poll_shutdown() -> None:
        # Tk must be driven from this thread, so ROS shutdown is polled instead of using on_shutdown.
        if rospy.is_shutdown():
            root.destroy()
        else:
            root.after(200, poll_shutdown)

    root.after(200, poll_shutdown)
    root.mainloop()
