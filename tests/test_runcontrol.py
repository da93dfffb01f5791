"""lib.run.runcontrol: a second process on the same result is refused; the lock dies with its holder."""
import os
import signal
import subprocess
import sys
import time

import pytest

from lib.run.runcontrol import hold_lock
from tests.conftest import ROOT

HOLDER = ("import sys, time; sys.path.insert(0, {root!r}); from lib.run.runcontrol import hold_lock; "
          "hold_lock({out!r}); print('held', flush=True); time.sleep(60)")


def test_second_holder_refused_until_the_first_is_killed(tmp_path):
    out = str(tmp_path / "sub" / "run.h5")
    child = subprocess.Popen([sys.executable, "-c", HOLDER.format(root=ROOT, out=out)],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "held"
        with pytest.raises(OSError, match="being run by another process"):
            hold_lock(out)
    finally:
        child.send_signal(signal.SIGKILL)        # as kill -9: no clean-up code runs
        child.wait()
    for _ in range(50):                          # the kernel has dropped the lock
        try:
            hold_lock(out)
            break
        except OSError:
            time.sleep(0.05)
    else:
        pytest.fail("lock still held after its process was killed")
    assert os.path.exists(out + ".lock") and not os.path.exists(out)
