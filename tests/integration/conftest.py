"""Multi-process tests of the distributed system. Every run happens inside a private network namespace
(`copulacov launch --isolated`, or `unshare` around a helper), so no LCM datagram leaves the machine."""

from __future__ import annotations

import pytest

from netns_helpers import run_copulacov


@pytest.fixture
def copulacov_cli():
    return run_copulacov
