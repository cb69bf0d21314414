import pytest

from harness.vlm.jsonparse import JSONExtractionError, extract_json_object


@pytest.mark.parametrize(
    "text",
    ['{"a": 1}', '```json\n{"a": 1}\n```', 'Here is my answer: {"a": 1} hope it helps', '```\n{"a": 1}```'],
)
def test_extracts_objects_from_model_text(text: str) -> None:
    assert extract_json_object(text) == {"a": 1}


@pytest.mark.parametrize("text", ['{"a": 1', "no json here", "[1, 2]"])
def test_reports_missing_or_truncated_json(text: str) -> None:
    with pytest.raises(JSONExtractionError):
        extract_json_object(text)
