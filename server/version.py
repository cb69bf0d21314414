"""What produced a result: MotorMind's version and commit, and the simulator's library versions
(the same functions as every episode's manifest, `harness.manifest`)."""

from __future__ import annotations

from harness.manifest import git_commit, package_version

PACKAGES = ("motormind", "mujoco", "mink", "numpy")


def version_info() -> dict[str, str | None]:
    """{"motormind": version, "commit": ..., "mujoco": ..., "mink": ..., "numpy": ...}."""
    info: dict[str, str | None] = {name: package_version(name) for name in PACKAGES}
    info["commit"] = git_commit()
    return info


__all__ = ["PACKAGES", "git_commit", "package_version", "version_info"]
