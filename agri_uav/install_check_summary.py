#!/usr/bin/env python3
"""tools/install_check.sh's last step: SUMMARY.json of the mission flown from the install space, one line; exit 0
when it succeeded with all five targets reached (1 otherwise)."""
import json
import sys
from typing import List, Optional


def main(argv: Optional[List[str]] = None) -> int:
    """:param argv: [the summary.json path] (default sys.argv[1:])."""
    path = (sys.argv[1:] if argv is None else argv)[0]
    s = json.load(open(path, encoding="utf-8"))
    print(f"[install-check] mission: success {s.get('success')} ({s.get('done_reason')}), "
          f"{s.get('targets_reached')}/5 targets, mission time {s.get('mission_time_s')} s, U-Net {s.get('unet')}")
    return 0 if s.get("success") and s.get("targets_reached") == 5 else 1


if __name__ == "__main__":
    sys.exit(main())
