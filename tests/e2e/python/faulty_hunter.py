#!/usr/bin/env python3
"""The example vertex hunter, made to misbehave at a tick, for the end-to-end tests:

    faulty_hunter.py crash 50   # exits with status 3 at tick 50
    faulty_hunter.py hang 50    # stops answering at tick 50 (alive, silent) for good
    faulty_hunter.py nan 50     # sends NaN commands from tick 50 on
"""

import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "agents", "python", "examples"))

from swarmhunt import Attitude, main  # noqa: E402
from vertex_hunter import VertexHunter  # noqa: E402

MODE, AT = sys.argv[1], int(sys.argv[2])


class FaultyHunter(VertexHunter):
    def step(self, seen, neighbours, orders):
        if seen.tick >= AT:
            if MODE == "crash":
                print(f"crashing on purpose at tick {seen.tick}", file=sys.stderr, flush=True)
                os._exit(3)
            if MODE == "hang":
                while True:
                    time.sleep(1)
            if MODE == "nan":
                return Attitude(float("nan"), 0.0, 0.0, float("nan"))
        return super().step(seen, neighbours, orders)


if __name__ == "__main__":
    main(FaultyHunter)
