"""Suite-wide settings.

Image size: the simulation renders 640x480 by default (sim.cameras.DEFAULT_SIZE, what a model
sees); the tests render 320x240 unless a test passes `image_size` itself, because `make test` runs
many whole episodes and a 640x480 frame costs about 4x as much (docs/cameras.md has the
numbers). Set here through the documented environment variable so that worker processes a test
starts inherit it too; export MOTORMIND_SIM_IMAGE_SIZE=640x480 to run the suite at full size.
"""

from __future__ import annotations

import os

try:
    from sim.cameras import IMAGE_SIZE_ENV
except ModuleNotFoundError:  # the harness-only run (tests/harness/test_without_mujoco.py) blocks sim
    IMAGE_SIZE_ENV = "MOTORMIND_SIM_IMAGE_SIZE"

TEST_IMAGE_SIZE = "320x240"
os.environ.setdefault(IMAGE_SIZE_ENV, TEST_IMAGE_SIZE)
