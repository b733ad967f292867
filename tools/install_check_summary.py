#!/usr/bin/env python3
"""tools/install_check.sh's last step: SUMMARY.json of the mission flown from the install space, one line; exit 0
when it succeeded with all five targets reached (1 otherwise)."""
import json
import sys


def main(path: str) -> int:
    s = json.load(open(path, encoding="utf-8"))
    print(f"[install-check] mission: success {s.get('success')} ({s.get('done_reason')}), "
          f"{s.get('targets_reached')}/5 targets, mission time {s.get('mission_time_s')} s, U-Net {s.get('unet')}")
    return 0 if s.get("success") and s.get("targets_reached") == 5 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
