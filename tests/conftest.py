"""Test set-up shared by the whole suite."""

import sys
from pathlib import Path

# Import the working tree, not a stale installed copy.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
