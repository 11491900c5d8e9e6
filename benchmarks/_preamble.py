"""What every ``bench_*.py`` script does before importing numpy or torch.

Import it first (``import _preamble``; the scripts run from this folder, so it
is on ``sys.path``):

- idle OpenMP threads sleep instead of spinning (``OMP_WAIT_POLICY=PASSIVE``,
  unless set): with the default policy, 2 torch threads on 2 cores that other
  processes also use spin-wait for each other and epochs take 10-100x longer;
  it must be set before torch loads libgomp;
- a checkout without the package installed imports its own ``seq2seq_pose``.
"""

import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

try:
    import seq2seq_pose  # noqa: F401
except ImportError:  # run from a checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
