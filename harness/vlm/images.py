"""Image encoding for model requests: resize to a max side, JPEG-encode, wrap as a data URL.

Frames arrive as upright RGB uint8 arrays (``ImagePart.rgb``). OpenCV works in BGR, so the
array is converted before ``cv2.imencode``; ``decode_data_url`` converts back to RGB.
"""

from __future__ import annotations

import base64
import binascii

import cv2
import numpy as np
from numpy.typing import NDArray

JPEG_DATA_URL_PREFIX = "data:image/jpeg;base64,"


def as_rgb_uint8(image: NDArray[np.generic]) -> NDArray[np.uint8]:
    """Return `image` as a contiguous HxWx3 uint8 RGB array (grey and RGBA are accepted)."""
    arr = np.asarray(image)
    if arr.ndim == 2:
        arr = np.repeat(arr[:, :, None], 3, axis=2)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4):
        raise ValueError(f"expected an HxWx3 RGB image, got shape {arr.shape}")
    if arr.shape[2] == 4:
        arr = arr[:, :, :3]
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"empty image of shape {arr.shape}")
    if arr.dtype != np.uint8:
        if np.issubdtype(arr.dtype, np.floating):
            # Floats in [0, 1] are the common convention; anything larger is taken as 0..255.
            scale = 255.0 if float(np.nanmax(arr)) <= 1.0 else 1.0
            arr = np.clip(np.nan_to_num(arr) * scale, 0, 255).round()
        else:
            arr = np.clip(arr, 0, 255)
        arr = arr.astype(np.uint8)
    return np.ascontiguousarray(arr)


def resize_max_side(rgb: NDArray[np.uint8], max_side: int | None) -> NDArray[np.uint8]:
    """Shrink so that the longer side is at most `max_side` pixels, keeping the aspect ratio.

    Never upscales. `None` or a non-positive value leaves the image as it is.
    """
    if max_side is None or max_side <= 0:
        return rgb
    h, w = rgb.shape[:2]
    longest = max(h, w)
    if longest <= max_side:
        return rgb
    scale = max_side / longest
    new_w = max(1, round(w * scale))
    new_h = max(1, round(h * scale))
    resized = cv2.resize(rgb, (new_w, new_h), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(resized, dtype=np.uint8)


def encode_jpeg(rgb: NDArray[np.uint8], quality: int = 85) -> bytes:
    """JPEG-encode an RGB array (converted to BGR for OpenCV)."""
    if not 1 <= quality <= 100:
        raise ValueError(f"JPEG quality must be in 1..100, got {quality}")
    bgr = cv2.cvtColor(as_rgb_uint8(rgb), cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".jpg", bgr, [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
    if not ok:
        raise ValueError("cv2.imencode failed to encode the image as JPEG")
    return bytes(buf.tobytes())


def to_jpeg_data_url(rgb: NDArray[np.generic], max_side: int | None = 512, quality: int = 85) -> str:
    """Resize (longer side <= `max_side`) and encode as ``data:image/jpeg;base64,...``."""
    img = resize_max_side(as_rgb_uint8(rgb), max_side)
    return JPEG_DATA_URL_PREFIX + base64.b64encode(encode_jpeg(img, quality)).decode("ascii")


def decode_data_url(url: str) -> NDArray[np.uint8]:
    """Decode a base64 image data URL back into an RGB array (for tests and debugging)."""
    if not url.startswith("data:image/") or ";base64," not in url:
        raise ValueError(f"not a base64 image data URL: {url[:40]!r}")
    try:
        raw = base64.b64decode(url.split(";base64,", 1)[1], validate=True)
    except (binascii.Error, ValueError) as exc:
        raise ValueError(f"invalid base64 payload in data URL: {exc}") from exc
    bgr = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError("data URL payload is not a decodable image")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
