"""An OpenAPI 3.0 rendition of the service's 3.1 schema, for Swagger UI only.

FastAPI writes OpenAPI 3.1. Swagger UI 5 reads a 3.1 document through its ApiDOM layer, which
takes about twice the browser time of its 3.0 path before the operations list appears (the
same schema, only relabelled, was measured both ways). ``/docs`` therefore reads this
rendition; ``/openapi.json`` (clients, ReDoc, schemathesis) stays the 3.1 original.

The rewrite is what 3.0 can say of the JSON Schema 2020-12 keywords FastAPI and pydantic emit:

- ``anyOf``/``oneOf`` with ``{"type": "null"}`` and ``type: [..., "null"]`` -> ``nullable``;
- numeric ``exclusiveMinimum``/``exclusiveMaximum`` -> ``minimum``/``maximum`` with the
  boolean flag;
- ``const`` -> a one-value ``enum``; ``examples`` (a list) -> ``example`` (its first);
- ``contentMediaType`` on a string (an uploaded file) -> ``format: binary``;
- a ``$ref`` with sibling keywords (ignored by 3.0) -> ``allOf: [{$ref}]`` beside them.

Anything else is left as it is (Swagger UI shows unknown keywords, it does not reject them).
"""

from __future__ import annotations

import copy
from typing import Any

VERSION = "3.0.3"
_NULL = {"type": "null"}
# keywords whose value is one schema / a list of schemas / a map of name -> schema
_ONE = ("items", "not", "additionalProperties", "contains", "propertyNames")
_MANY = ("allOf", "anyOf", "oneOf", "prefixItems")
_MAP = ("properties", "patternProperties", "$defs", "definitions")


def schema(s: Any) -> Any:
    """One JSON Schema (2020-12, as in OpenAPI 3.1) as an OpenAPI 3.0 Schema Object."""
    if not isinstance(s, dict):
        return s  # `true`/`false` schemas, or not a schema
    out = dict(s)
    for k in _ONE:
        if isinstance(out.get(k), dict):
            out[k] = schema(out[k])
    for k in _MANY:
        if isinstance(out.get(k), list):
            out[k] = [schema(x) for x in out[k]]
    for k in _MAP:
        if isinstance(out.get(k), dict):
            out[k] = {name: schema(x) for name, x in out[k].items()}

    t = out.get("type")
    if isinstance(t, list):
        rest = [x for x in t if x != "null"]
        if len(rest) < len(t):
            out["nullable"] = True
        if len(rest) == 1:
            out["type"] = rest[0]
        elif rest:
            del out["type"]
            out["anyOf"] = [{"type": x} for x in rest]
        else:
            del out["type"]
    for k in ("anyOf", "oneOf"):
        alts = out.get(k)
        if not isinstance(alts, list) or _NULL not in alts:
            continue
        rest = [x for x in alts if x != _NULL]
        out["nullable"] = True
        if len(rest) == 1:
            del out[k]
            only = rest[0]
            if "$ref" in only:
                out["allOf"] = [only, *out.get("allOf", [])]
            else:
                for kk, vv in only.items():
                    out.setdefault(kk, vv)
        elif rest:
            out[k] = rest
        else:
            del out[k]
    for excl, bound in (("exclusiveMinimum", "minimum"), ("exclusiveMaximum", "maximum")):
        v = out.get(excl)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out[bound] = v
            out[excl] = True
    if "const" in out:
        out["enum"] = [out.pop("const")]
    if isinstance(out.get("examples"), list):
        ex = out.pop("examples")
        if ex:
            out.setdefault("example", ex[0])
    if "contentMediaType" in out:
        out.pop("contentMediaType")
        out.pop("contentEncoding", None)
        if out.get("type") == "string":
            out.setdefault("format", "binary")
    if "$ref" in out and len(out) > 1:
        out["allOf"] = [{"$ref": out.pop("$ref")}, *out.get("allOf", [])]
    return out


def _content(content: Any) -> None:
    for media in (content or {}).values():
        if isinstance(media, dict) and "schema" in media:
            media["schema"] = schema(media["schema"])


def document(openapi: dict[str, Any]) -> dict[str, Any]:
    """The whole OpenAPI 3.1 document ``openapi`` rewritten as 3.0 (a copy; it is not changed)."""
    doc = copy.deepcopy(openapi)
    doc["openapi"] = VERSION
    doc.pop("jsonSchemaDialect", None)
    doc.pop("webhooks", None)
    info = doc.get("info", {})
    info.pop("summary", None)
    info.get("license", {}).pop("identifier", None)
    comps = doc.get("components", {})
    comps["schemas"] = {k: schema(v) for k, v in comps.get("schemas", {}).items()}
    for item in doc.get("paths", {}).values():
        for op in [item, *(v for v in item.values() if isinstance(v, dict))]:
            for p in op.get("parameters", []) or []:
                if isinstance(p, dict) and "schema" in p:
                    p["schema"] = schema(p["schema"])
            body = op.get("requestBody")
            if isinstance(body, dict):
                _content(body.get("content"))
            for resp in (op.get("responses") or {}).values():
                if isinstance(resp, dict):
                    _content(resp.get("content"))
                    for hdr in (resp.get("headers") or {}).values():
                        if isinstance(hdr, dict) and "schema" in hdr:
                            hdr["schema"] = schema(hdr["schema"])
    return doc
