"""Dataset export of stored episodes (`motormind export`): the LeRobot v3.0 format (docs/export.md)."""

from server.export.lerobot import CODEBASE_VERSION, ExportError, ExportSummary, export_lerobot

__all__ = ["CODEBASE_VERSION", "ExportError", "ExportSummary", "export_lerobot"]
