"""The OpenAPI 3.0 rendition Swagger UI reads (app.api.openapi30, /docs/openapi-3.0.json)."""

from __future__ import annotations

import json
from typing import Any

from fastapi.testclient import TestClient

from app.api import openapi30


# 2020-12 keywords / forms OpenAPI 3.0 has no word for
def _leftovers(node: Any, path: str = "") -> list[str]:
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            here = f"{path}/{k}"
            if k in ("exclusiveMinimum", "exclusiveMaximum") and not isinstance(v, bool):
                out.append(here)
            if k in ("const", "contentMediaType", "prefixItems", "$defs"):
                out.append(here)
            if k == "type" and (isinstance(v, list) or v == "null"):
                out.append(here)
            if k == "$ref" and len(node) > 1:
                out.append(path)
            out.extend(_leftovers(v, here))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.extend(_leftovers(v, f"{path}/{i}"))
    return out


def test_schema_keywords_are_rewritten() -> None:
    s = {"anyOf": [{"type": "number", "exclusiveMinimum": 0, "maximum": 5}, {"type": "null"}],
         "title": "Rpm", "default": None}
    assert openapi30.schema(s) == {"title": "Rpm", "default": None, "nullable": True,
                                   "type": "number", "minimum": 0, "exclusiveMinimum": True,
                                   "maximum": 5}
    ref = openapi30.schema({"anyOf": [{"$ref": "#/components/schemas/X"}, {"type": "null"}]})
    assert ref == {"nullable": True, "allOf": [{"$ref": "#/components/schemas/X"}]}
    assert openapi30.schema({"type": ["integer", "null"]}) == {"type": "integer", "nullable": True}
    assert openapi30.schema({"const": "ok", "type": "string"}) == {"enum": ["ok"], "type": "string"}
    assert openapi30.schema({"type": "string", "contentMediaType": "application/octet-stream"}) \
        == {"type": "string", "format": "binary"}
    assert openapi30.schema({"$ref": "#/x", "description": "d"}) == {"description": "d",
                                                                     "allOf": [{"$ref": "#/x"}]}
    # nested: properties, items, additionalProperties
    nested = openapi30.schema({"type": "object", "properties": {"a": {"type": "array", "items": {
        "anyOf": [{"type": "string"}, {"type": "null"}]}}}, "additionalProperties": {"const": 1}})
    assert nested["properties"]["a"]["items"] == {"type": "string", "nullable": True}
    assert nested["additionalProperties"] == {"enum": [1]}


def test_swagger_reads_a_3_0_rendition_of_the_same_operations(client: TestClient) -> None:
    original = client.get("/openapi.json").json()
    before = json.dumps(original, sort_keys=True)
    r = client.get("/docs/openapi-3.0.json")
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/json")
    doc = r.json()
    assert original["openapi"].startswith("3.1") and doc["openapi"] == "3.0.3"
    assert json.dumps(client.get("/openapi.json").json(), sort_keys=True) == before  # untouched
    assert {p: sorted(ops) for p, ops in doc["paths"].items()} == \
        {p: sorted(ops) for p, ops in original["paths"].items()}
    assert doc["components"]["schemas"].keys() == original["components"]["schemas"].keys()
    assert not _leftovers(doc), _leftovers(doc)[:10]
    assert _leftovers(original)  # the 3.1 original does use them: the check can fail
    assert 'url: \'/docs/openapi-3.0.json\'' in client.get("/docs").text
