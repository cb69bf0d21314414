"""`BoardSpec`: a ChArUco board, written `COLSxROWS:SQUARE_MM:MARKER_MM:DICTIONARY` (e.g. 7x5:35:26:DICT_5X5_100)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from hardware.calibration.errors import CalibrationError

DEFAULT_BOARD = "7x5:35:26:DICT_5X5_100"
"""245 x 175 mm of squares: fits A4 landscape at 100 % scale with printer margins."""


def dictionaries() -> list[str]:
    """The predefined ArUco dictionary names OpenCV knows."""
    return sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_") and not n.endswith(("h5", "h9", "h10", "h11", "h12")))


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board in millimetres: `squares` (columns, rows), square and marker side lengths, the
    ArUco dictionary. `legacy` selects OpenCV's pre-4.6 layout (boards printed by calib.io and old
    OpenCV with an even number of rows)."""

    squares: tuple[int, int]
    square_mm: float
    marker_mm: float
    dictionary: str = "DICT_5X5_100"
    legacy: bool = False

    def __post_init__(self) -> None:
        cols, rows = self.squares
        if cols < 3 or rows < 3:
            raise CalibrationError(f"board: need at least 3x3 squares, got {cols}x{rows}")
        if not 0 < self.marker_mm < self.square_mm:
            raise CalibrationError(f"board: marker side ({self.marker_mm} mm) must be positive and smaller than "
                                   f"the square side ({self.square_mm} mm)")
        if self.dictionary not in dictionaries():
            raise CalibrationError(f"board: unknown dictionary {self.dictionary!r}; available: {', '.join(dictionaries())}")
        markers = cols * rows // 2
        size = int(self.dictionary.split("_")[-1]) if self.dictionary.split("_")[-1].isdigit() else 1 << 30
        if markers > size:
            raise CalibrationError(f"board: {cols}x{rows} needs {markers} markers but {self.dictionary} has {size}")

    @classmethod
    def parse(cls, text: str) -> BoardSpec:
        """From `COLSxROWS:SQUARE_MM:MARKER_MM[:DICTIONARY][:legacy]`."""
        parts = text.strip().split(":")
        try:
            cols, rows = (int(v) for v in parts[0].lower().split("x"))
            square, marker = float(parts[1]), float(parts[2])
        except (ValueError, IndexError):
            raise CalibrationError(f"board spec {text!r}: expected COLSxROWS:SQUARE_MM:MARKER_MM[:DICTIONARY][:legacy], "
                                   f"e.g. {DEFAULT_BOARD}") from None
        rest = parts[3:]
        legacy = "legacy" in rest
        names = [p for p in rest if p != "legacy"]
        return cls((cols, rows), square, marker, names[0] if names else "DICT_5X5_100", legacy)

    def __str__(self) -> str:
        text = f"{self.squares[0]}x{self.squares[1]}:{self.square_mm:g}:{self.marker_mm:g}:{self.dictionary}"
        return text + (":legacy" if self.legacy else "")

    @property
    def size_mm(self) -> tuple[float, float]:
        return self.squares[0] * self.square_mm, self.squares[1] * self.square_mm

    def board(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        board = cv2.aruco.CharucoBoard(self.squares, self.square_mm, self.marker_mm, dictionary)
        board.setLegacyPattern(self.legacy)
        return board

    def image(self, px_per_mm: float = 10.0, margin_mm: float = 10.0) -> NDArray[np.uint8]:
        """The board to print (grey uint8) with a white margin; at `px_per_mm` 10 that is 254 dpi —
        print at 100 % scale and measure a square afterwards."""
        w, h = self.size_mm
        margin = round(margin_mm * px_per_mm)
        size = (round(w * px_per_mm) + 2 * margin, round(h * px_per_mm) + 2 * margin)
        return np.asarray(self.board().generateImage(size, marginSize=margin, borderBits=1), dtype=np.uint8)

    def image_to_board(self, px_per_mm: float, margin_mm: float) -> NDArray[np.float64]:
        """3x3 homography from board millimetres (x, y, 1) to pixel coordinates of `image(...)`."""
        offset = round(margin_mm * px_per_mm) - 0.5
        return np.array([[px_per_mm, 0.0, offset], [0.0, px_per_mm, offset], [0.0, 0.0, 1.0]])
