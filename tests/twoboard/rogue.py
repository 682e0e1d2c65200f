"""A host on the boards' link that tries to steer the car: publishes a steering value on the command key.

Run inside the third namespace by the two-board tests. It prints one JSON line: whether it saw a
subscriber (matching status) and how many messages it put.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time

import zenoh

from lanepilot.bus.messages import Steering
from lanepilot.bus.session import remote_config_dict, to_zenoh
from lanepilot.bus.topics import STEERING
from lanepilot.stages.serial.protocol import value_to_position


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--endpoint", required=True)
    parser.add_argument("--vehicle", required=True)
    parser.add_argument("--ca", required=True)
    parser.add_argument("--cert", default="")
    parser.add_argument("--key", default="")
    parser.add_argument("--value", type=int, default=77)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    conf = remote_config_dict(args.endpoint, args.ca, args.cert, args.key, timeout_ms=int(args.seconds * 1000))
    width = 320
    position = value_to_position(args.value, width)
    puts = 0
    matched = False
    try:
        session = zenoh.open(to_zenoh(conf))
    except zenoh.ZError as error:
        sys.stdout.write(json.dumps({"connected": False, "error": str(error).splitlines()[0]}) + "\n")
        return 0
    with session:
        pub = session.declare_publisher(STEERING.key(args.vehicle))
        deadline = time.monotonic() + args.seconds
        while time.monotonic() < deadline:
            matched = matched or pub.matching_status.matching
            msg = Steering(width=width, height=240, roi_top=120, position=position, stop=False)
            msg.header.capture_ns = time.monotonic_ns()
            pub.put(msg.encode())
            puts += 1
            time.sleep(1 / 30)
    sys.stdout.write(json.dumps({"connected": True, "matched": matched, "puts": puts}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
