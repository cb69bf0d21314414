"""Model backends: the VLM protocol and its implementations (OpenAI-compatible, replay)."""

from harness.vlm import registry
from harness.vlm.images import decode_data_url, resize_max_side, to_jpeg_data_url
from harness.vlm.openai_client import OpenAIClient, OpenAIConfig, PingResult, parse_retry_after
from harness.vlm.protocol import VLM, ContentPart, ImagePart, Message, TextPart, VLMRequest, VLMResult
from harness.vlm.recording import RecordingVLM, request_hash
from harness.vlm.registry import BackendConfigError, BackendInfo, UnknownBackendError
from harness.vlm.replay import ReplayVLM, load_records

__all__ = [
    "VLM",
    "BackendConfigError",
    "BackendInfo",
    "ContentPart",
    "ImagePart",
    "Message",
    "OpenAIClient",
    "OpenAIConfig",
    "PingResult",
    "RecordingVLM",
    "ReplayVLM",
    "TextPart",
    "UnknownBackendError",
    "VLMRequest",
    "VLMResult",
    "decode_data_url",
    "load_records",
    "parse_retry_after",
    "registry",
    "request_hash",
    "resize_max_side",
    "to_jpeg_data_url",
]
