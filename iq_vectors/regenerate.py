"""Regenerate the golden vectors in this directory (``python iq_vectors/regenerate.py``).

The definitions live in ``rings_payload/tools/vectors.py``; ``rings vectors verify`` checks the
files against a fresh regeneration bit for bit.  Run this only when the firmware model
changes on purpose, and say so in the commit: HDL teams verify against these files.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rings_payload.tools.vectors import DEFAULT_DIR, write_all  # noqa: E402

if __name__ == "__main__":
    for meta in write_all(DEFAULT_DIR, force="--force" in sys.argv):
        print(f"{meta['name']}: {len(meta['stages'])} stages, "
              f"{meta['n_adc_samples']} ADC samples")
