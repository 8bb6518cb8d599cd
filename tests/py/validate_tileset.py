#!/usr/bin/env python3
"""validate_tileset.py: check a baked tileset.json.

    python3 validate_tileset.py TILESET_JSON --schema-dir DIR --extras-schema FILE
    python3 validate_tileset.py TILESET_JSON --schema-dir DIR --schema-only

Checks, in order:
  1. tileset.json against the official 3D Tiles 1.1 JSON schema
     (DIR/tileset.schema.json and the schemas it references; they use bare
     relative $ids and relative $refs, so every *.schema.json under DIR is
     registered under its real file:// URI and under its bare $id);
  2. tileset["extras"]["clearroute"] against our extras schema, and each
     content tile's extras.clearroute against its $defs/tileExtras;
  3. a few facts no schema can express: every content uri names an existing
     file relative to the tileset, whose size and SHA-256 are the ones its
     content.extras.clearroute records (checked against $defs/contentExtras),
     tile addresses are unique, every child is one of the four tiles of the
     level below inside its parent, level-0 tiles lie in grid.vertex_range,
     geometric errors do not grow towards the leaves, and the statistics are
     self-consistent.

With --schema-only (the cesium-terrain layout, an implicit tileset whose
tiles are not listed in it) only check 1 runs.
It does not look inside the tiles: validate_gltf.mjs and render_tile.mjs do.
Prints each error as "JSON-path: message" and exits 1 on any error; prints
"tileset.json valid: N tiles (C with content)" (N = all tiles in the tree)
on success.
"""

import argparse
import hashlib
import json
import pathlib
import sys
import urllib.parse

import jsonschema
import referencing
import referencing.jsonschema


def load_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def build_registry(schema_dir):
    """Registry of every *.schema.json under schema_dir.

    Each schema's $id is rewritten to its absolute file URI so relative
    $refs ("../common/rootProperty.schema.json", "featureTable.schema.json#/...")
    resolve against the file's real location; the original bare $id is kept as
    a second key."""
    resources = []
    for path in sorted(pathlib.Path(schema_dir).resolve().rglob("*.schema.json")):
        contents = load_json(path)
        bare_id = contents.get("$id", path.name)
        uri = path.as_uri()
        contents["$id"] = uri
        spec = referencing.jsonschema.specification_with(
            contents.get("$schema", "https://json-schema.org/draft/2020-12/schema"))
        resource = spec.create_resource(contents)
        resources.append((uri, resource))
        resources.append((bare_id, resource))
    if not resources:
        raise SystemExit(f"no *.schema.json files in {schema_dir}")
    return referencing.Registry().with_resources(resources)


def json_path(error, prefix="$"):
    return prefix + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path)


def schema_errors(schema, instance, registry=None, prefix="$"):
    """'path: message' for every schema violation (prefix = path of instance)."""
    cls = jsonschema.validators.validator_for(schema)
    validator = cls(schema, registry=registry) if registry is not None else cls(schema)
    out = []
    for e in sorted(validator.iter_errors(instance), key=lambda e: [str(p) for p in e.absolute_path]):
        msg = e.message
        if e.context:  # oneOf/anyOf: say why each alternative failed
            msg += " (" + "; ".join(sorted({c.message for c in e.context})) + ")"
        out.append(f"{json_path(e, prefix)}: {msg}")
    return out


def get(obj, *keys):
    """obj[k1][k2]... or None if any level is missing or not an object."""
    for k in keys:
        if not isinstance(obj, dict):
            return None
        obj = obj.get(k)
    return obj


def walk(tile, path="$.root", parent=None):
    """(path, tile, parent) for every tile object in the tree."""
    if not isinstance(tile, dict):
        return
    yield path, tile, parent
    children = tile.get("children")
    for i, child in enumerate(children if isinstance(children, list) else []):
        yield from walk(child, f"{path}.children[{i}]", tile)


def content_uris(tile, path):
    if "content" in tile:
        yield f"{path}.content.uri", get(tile, "content", "uri")
    contents = tile.get("contents")
    for i, c in enumerate(contents if isinstance(contents, list) else []):
        yield f"{path}.contents[{i}].uri", get(c, "uri")


def sub_schema(schema, name):
    """$defs[name] of schema as a schema of its own (its $refs still resolve)."""
    sub = dict(schema["$defs"][name])
    sub["$defs"] = schema["$defs"]
    sub["$schema"] = schema.get("$schema")
    return sub


def valid_record(schema, record, path, errors):
    """Appends why `record` (one of a content tile's extras objects) is missing or invalid."""
    if record is None:
        errors.append(f"{path}: missing on a content tile")
        return False
    errs = schema_errors(schema, record, prefix=path)
    errors += errs
    return not errs


def check_semantics(tileset, tileset_path, extras_schema):
    errors = []
    base = pathlib.Path(tileset_path).resolve().parent
    grid = get(tileset, "extras", "clearroute", "grid") or {}
    vertex_range, cells, levels = grid.get("vertex_range"), grid.get("tile_cells"), grid.get("levels")
    tile_schema = sub_schema(extras_schema, "tileExtras")
    content_schema = sub_schema(extras_schema, "contentExtras")
    seen = {}
    count = 0
    if isinstance(tileset["root"], dict) and "refine" not in tileset["root"]:
        errors.append("$.root.refine: required on the root tile")
    for path, tile, parent in walk(tileset["root"]):
        count += 1
        if "refine" in tile and tile["refine"] not in ("ADD", "REPLACE"):
            errors.append(f"{path}.refine: {tile['refine']!r} is not ADD or REPLACE")
        ge, parent_ge = tile.get("geometricError"), get(parent, "geometricError")
        if isinstance(ge, (int, float)) and isinstance(parent_ge, (int, float)) and ge > parent_ge:
            errors.append(f"{path}.geometricError: {ge} is larger than its parent's {parent_ge}")
        has_content = False
        for upath, uri in content_uris(tile, path):
            has_content = True
            if not isinstance(uri, str):
                continue  # the schema check reports it
            if "implicitTiling" in tile:
                continue  # a template uri, not a file
            parsed = urllib.parse.urlsplit(uri)
            if parsed.scheme or parsed.netloc:
                errors.append(f"{upath}: {uri!r} is not a relative file uri")
                continue
            file = base / urllib.parse.unquote(parsed.path)
            if not file.is_file():
                errors.append(f"{upath}: {uri!r} does not exist (relative to {base})")
                continue
            record = get(tile, "content", "extras", "clearroute")
            if not valid_record(content_schema, record, f"{path}.content.extras.clearroute", errors):
                continue
            data = file.read_bytes()
            if len(data) != record["bytes"]:
                errors.append(f"{path}.content.extras.clearroute.bytes: {record['bytes']}, but {uri} has {len(data)}")
            if hashlib.sha256(data).hexdigest() != record["sha256"]:
                errors.append(f"{path}.content.extras.clearroute.sha256: not the SHA-256 of {uri}")
        if not has_content:
            continue
        extras = get(tile, "extras", "clearroute")
        if not valid_record(tile_schema, extras, f"{path}.extras.clearroute", errors):
            continue
        key = (extras["level"], extras["tile"][0], extras["tile"][1])
        if key in seen:
            errors.append(f"{path}.extras.clearroute: level {key[0]} tile {list(key[1:])} already used by {seen[key]}")
        seen[key] = path
        if isinstance(levels, int) and key[0] >= levels:
            errors.append(f"{path}.extras.clearroute.level: {key[0]} but grid.levels is {levels}")
        parent_extras = get(parent, "extras", "clearroute")
        if isinstance(parent_extras, dict) and "level" in parent_extras:
            # A child is inside its parent: one level below, or more where the levels between hold
            # no tile there (one row or column of their vertices, tile-format.md).
            up = parent_extras["level"] - key[0]
            if up < 1 or key[1] >> up != parent_extras["tile"][0] or key[2] >> up != parent_extras["tile"][1]:
                errors.append(f"{path}: level {key[0]} tile {list(key[1:])} is not inside its parent's "
                              f"level {parent_extras['level']} tile {parent_extras['tile']}")
        if key[0] == 0 and isinstance(vertex_range, list) and len(vertex_range) == 4 and isinstance(cells, int):
            x, y = key[1], key[2]
            if not (x * cells < vertex_range[2] and (x + 1) * cells > vertex_range[0] and
                    y * cells < vertex_range[3] and (y + 1) * cells > vertex_range[1]):
                errors.append(f"{path}.extras.clearroute.tile: {[x, y]} holds no vertex of grid.vertex_range {vertex_range}")

    st = get(tileset, "extras", "clearroute", "statistics")
    grid = get(tileset, "extras", "clearroute", "grid")
    try:
        if st["height_min_m"] > st["height_max_m"]:
            errors.append("$.extras.clearroute.statistics: height_min_m > height_max_m")
        if st["source_void_posts"] > st["source_posts"]:
            errors.append("$.extras.clearroute.statistics: source_void_posts > source_posts")
        if st["filled_vertices"] > st["grid_vertices"]:
            errors.append("$.extras.clearroute.statistics: filled_vertices > grid_vertices")
        r = grid["vertex_range"]
        if st["grid_vertices"] > (r[2] - r[0] + 1) * (r[3] - r[1] + 1):
            errors.append("$.extras.clearroute.statistics.grid_vertices: "
                          f"{st['grid_vertices']} is more than grid.vertex_range holds")
    except (KeyError, TypeError, IndexError, AttributeError):
        pass  # missing or mistyped fields: the schema check reports them
    return count, len(seen), errors


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tileset")
    ap.add_argument("--schema-dir", required=True, help="directory of the 3D Tiles 1.1 *.schema.json files")
    ap.add_argument("--extras-schema", help="schema of tileset.extras.clearroute")
    ap.add_argument("--schema-only", action="store_true", help="only the 3D Tiles 1.1 schema check")
    args = ap.parse_args()
    if not args.schema_only and not args.extras_schema:
        ap.error("--extras-schema is required unless --schema-only")

    try:
        tileset = load_json(args.tileset)
    except (OSError, ValueError) as e:
        print(f"{args.tileset}: cannot read JSON: {e}")
        return 1
    root_schema = pathlib.Path(args.schema_dir).resolve() / "tileset.schema.json"
    if not root_schema.is_file():
        print(f"{root_schema}: not found (--schema-dir must be the 3D Tiles 1.1 schema directory)")
        return 2
    registry = build_registry(args.schema_dir)
    root_uri = root_schema.as_uri()
    tileset_schema = registry.contents(root_uri)

    errors = schema_errors(tileset_schema, tileset, registry)
    if args.schema_only:
        for e in errors:
            print(e)
        if errors:
            print(f"{args.tileset}: {len(errors)} error(s)")
            return 1
        print("tileset.json valid against the 3D Tiles 1.1 schema")
        return 0
    extras_schema = load_json(args.extras_schema)
    if not isinstance(tileset, dict):
        errors.append("$: tileset is not a JSON object")
        tileset = {}
    extras = get(tileset, "extras", "clearroute")
    if extras is None:
        errors.append("$.extras.clearroute: missing")
    else:
        errors += schema_errors(extras_schema, extras, prefix="$.extras.clearroute")
    count, with_content = 0, 0
    if "root" in tileset:
        count, with_content, errs = check_semantics(tileset, args.tileset, extras_schema)
        errors += errs

    for e in errors:
        print(e)
    if errors:
        print(f"{args.tileset}: {len(errors)} error(s)")
        return 1
    print(f"tileset.json valid: {count} tiles ({with_content} with content)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
