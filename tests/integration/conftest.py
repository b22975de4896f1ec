"""Multi-process tests of the distributed system. Every run happens inside a private network namespace
(`copulacov launch --isolated`, or `unshare` around a helper), so no LCM datagram leaves the machine."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.fixture
def copulacov_cli():
    def run(*args, timeout=600):
        return subprocess.run(
            [sys.executable, "-m", "copulacov", *map(str, args)], capture_output=True, text=True, timeout=timeout
        )

    return run
