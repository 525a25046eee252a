"""A torchrun entry point for tests/test_integrity.py (not a test itself): ``svgnet`` whose
rank 1 sees a clock that jumps 10 hours ahead after training starts, so rank 1 alone is past
any ``--max-minutes`` deadline after its first step (as a slow or preempted rank would be).
"""

import os
import time
import types

import svgnet.engine.loop

if __name__ == "__main__" and os.environ.get("RANK") == "1":
    _calls = [0]

    def _skewed() -> float:
        _calls[0] += 1
        return time.monotonic() + (0.0 if _calls[0] == 1 else 36000.0)  # the first call sets the deadline

    svgnet.engine.loop.time = types.SimpleNamespace(monotonic=_skewed)

if __name__ == "__main__":  # pytest's --doctest-modules imports this file: it must not run then
    from cli.svgnet import main

    main()
