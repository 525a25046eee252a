"""worker_pool: one Ctrl-C stops the job, whenever it comes; the parent's signal state is left as it was."""

import multiprocessing as mp
import os
import signal
import threading

import pytest

from svgkit.files import worker_pool


METHODS = [m for m in ("fork", "spawn") if m in mp.get_all_start_methods()]


def _sigint_blocked() -> bool:
    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set())


@pytest.mark.parametrize("method", METHODS)
def test_the_block_runs_and_leaves_sigint_as_it_was(method):
    before = signal.getsignal(signal.SIGINT)
    with worker_pool(2, method=method) as pool:
        assert pool.map(abs, [-1, -2, 3]) == [1, 2, 3]
    assert signal.getsignal(signal.SIGINT) is before
    assert not _sigint_blocked()


@pytest.mark.parametrize("other_thread", [False, True])
@pytest.mark.parametrize("method", METHODS)
def test_a_ctrl_c_while_the_workers_start_is_not_lost(monkeypatch, method, other_thread):
    # The Ctrl-C arrives after the workers are forked and before the block is entered: where
    # the parent used to ignore SIGINT, and the job ran on to its end. Another thread of the
    # process (torch's, a test runner's) may be the one the kernel gives the signal to.
    if other_thread:
        stop = threading.Event()
        helper = threading.Thread(target=stop.wait, daemon=True)
        helper.start()
    ctx_type = type(mp.get_context(method))
    real = ctx_type.Pool
    pools = []

    def pool_then_ctrl_c(self, *args, **kwargs):
        pools.append(real(self, *args, **kwargs))
        os.kill(os.getpid(), signal.SIGINT)
        return pools[-1]

    monkeypatch.setattr(ctx_type, "Pool", pool_then_ctrl_c)
    ran = []
    with pytest.raises(KeyboardInterrupt):
        with worker_pool(2, method=method) as pool:
            ran.append(pool.map(abs, [-1]))
    assert ran == []
    assert pools and not any(p.is_alive() for p in pools[0]._pool)  # terminated, not left running
    assert not _sigint_blocked()
    if other_thread:
        stop.set()
        helper.join()



def _deaf_to_sigterm() -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


@pytest.mark.skipif("fork" not in METHODS, reason="needs the fork start method (POSIX)")
def test_a_worker_that_will_not_leave_is_killed_and_the_error_still_raised():
    # Pool.terminate() alone SIGTERMs the workers and joins them without end: busy workers
    # that ignore it (one stuck so hung Resampled.fill's early stop for good) must not hang
    # the job past worker_pool's grace period.
    import time

    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="stop"):
        with worker_pool(2, _deaf_to_sigterm, method="fork") as pool:
            pool.map_async(time.sleep, [60, 60], chunksize=1)
            workers = list(pool._pool)
            time.sleep(0.5)  # both asleep in their task
            raise RuntimeError("stop")
    assert time.monotonic() - t0 < 20  # the grace period (2 s), the kill, the join: not the 60 s
    assert not any(p.is_alive() for p in workers)
