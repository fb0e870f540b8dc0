#!/usr/bin/env python3
"""Generate the C tables of the controller parameters from their schema.

    gen_schema.py OUT.h params/schema.toml

params/schema.toml lists every controller parameter once (its comment describes the
fields).  OUT.h (build/fw-gen/ctl_schema.h) holds X-macro tables of it:

    CTL_SCHEMA_CONTROLLERS(X)   X(NAME, "name")                      the controllers, in order
    CTL_U_<NAME>, CTL_U_ALL     the users bit of each controller
    CTL_SCHEMA_PARAMS(X)        X(ID, "section", "key", lo, hi, users, TYPE)
                                every parameter in the schema's order (the SIL's INI reader)
    CTL_SCHEMA_FW_<NAME>(X)     X(ID, "name.section.key", PAGE, page_type, member, TYPE, lo, hi, DEFAULT)
                                the controller's firmware page (firmware/app/ecu_params.c: its
                                parameter ids, CAN names, ranges; DEFAULT is the macro of
                                firmware/tools/gen_params.py for params/ctl_<name>.ini)
    CTL_SCHEMA_FW2_<NAME>(X)    the same for its parameters with fw_block = 2: added after the
                                first release, so ecu_params.c gives them ids after all others
    CTL_SCHEMA_CFG_<NAME>(X)    X(ID, TYPE, cfg_type, field)  the library cfg field each parameter sets
                                (firmware/app/ecu_ctl_cfg.c maps them)
    CTL_SCHEMA_CFG_ALSO_<NAME>(X) X(ID, cfg_type, field)  the fields it sets besides (u_min = -u_max)
    CTL_SCHEMA_SILONLY_<NAME>(X) X(ID, TYPE, cfg_type, field) its parameters without a firmware id

TYPE is REAL, COEF or U32.  The schema is checked here (unknown fields, users, sections
without a prefix, ranges, start values, the tuned lists), so a mistake stops the build
with the parameter's name.  Standard library only (tomllib, Python >= 3.11): this runs in
every build.
"""
import os
import sys
import tomllib

TYPES = {"real": "REAL", "coef": "COEF", "u32": "U32"}
TUNES = ("log", "linear", "fixed", "derived")
PARAM_FIELDS = {"id", "unit", "range", "users", "type", "member", "cfg", "cfg_also", "firmware", "tune", "start", "search",
                "search_lo", "off", "why", "derived", "fw_block"}
CTL_FIELDS = {"page", "page_type", "fw_prefix", "cfg_type", "cfg_prefix", "tuned"}
COORD_FIELDS = {"tune", "start", "search", "why"}


class SchemaError(Exception):
    pass


def c_double(x):
    """Python's shortest round-trip text of the double x, as a C double literal."""
    r = repr(float(x))
    if "e" not in r and "." not in r:
        r += ".0"
    return f"({r})" if r.startswith("-") else r


def load(path):
    """The schema as (controllers, params, coordinates), checked; SchemaError names what is wrong."""
    with open(path, "rb") as f:
        try:
            doc = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise SchemaError(f"{path}: {e}") from None
    extra = set(doc) - {"controller", "param", "coordinate"}
    if extra:
        raise SchemaError(f"{path}: unknown table(s) {sorted(extra)}")
    ctls, params, coords = doc.get("controller", {}), doc.get("param", {}), doc.get("coordinate", {})
    if not ctls or not params:
        raise SchemaError(f"{path}: needs [controller.*] and [param.*] tables")
    for name, c in ctls.items():
        where = f"{path}: [controller.{name}]"
        if not name.isidentifier() or name.lower() != name:
            raise SchemaError(f"{where}: a controller name is lower-case letters, digits and _")
        if set(c) != CTL_FIELDS:
            raise SchemaError(f"{where}: needs exactly the fields {sorted(CTL_FIELDS)}, has {sorted(c)}")
    for key, c in coords.items():
        where = f"{path}: [coordinate.\"{key}\"]"
        if key in params or set(c) - COORD_FIELDS or c.get("tune") not in ("log", "linear"):
            raise SchemaError(f"{where}: a coordinate is no parameter and has tune = log | linear and "
                              f"only {sorted(COORD_FIELDS)}")
    ids = set()
    for key, p in params.items():
        where = f"{path}: [param.\"{key}\"]"
        sec, _, k = key.partition(".")
        if not sec or not k or "." in k:
            raise SchemaError(f"{where}: the name is section.key")
        if set(p) - PARAM_FIELDS:
            raise SchemaError(f"{where}: unknown field(s) {sorted(set(p) - PARAM_FIELDS)}")
        for f in ("id", "unit", "range", "users", "cfg", "tune"):
            if f not in p:
                raise SchemaError(f"{where}: missing field {f}")
        if p["id"] in ids or not p["id"].isidentifier() or p["id"].upper() != p["id"]:
            raise SchemaError(f"{where}: id {p['id']!r} is repeated or not an upper-case C name")
        ids.add(p["id"])
        lo, hi = p["range"]
        if not (isinstance(lo, (int, float)) and isinstance(hi, (int, float)) and lo < hi):
            raise SchemaError(f"{where}: range must be [lo, hi] with lo < hi")
        if p.get("type", "real") not in TYPES:
            raise SchemaError(f"{where}: type must be one of {sorted(TYPES)}")
        if p["tune"] not in TUNES:
            raise SchemaError(f"{where}: tune must be one of {TUNES}")
        if p["tune"] in ("log", "linear") and "start" not in p:
            raise SchemaError(f"{where}: a searched parameter needs its start value")
        if "start" in p and not lo <= p["start"] <= hi:
            raise SchemaError(f"{where}: start {p['start']} is outside the range")
        if p.get("fw_block", 1) not in (1, 2):
            raise SchemaError(f"{where}: fw_block is 1 (default) or 2 (ids after all others)")
        if p["tune"] == "derived" and "derived" not in p:
            raise SchemaError(f"{where}: a derived parameter says how (derived = ...)")
        if not p["users"] or set(p["users"]) - set(ctls):
            raise SchemaError(f"{where}: users must name controllers of the schema: {list(ctls)}")
        for u in p["users"]:
            c = ctls[u]
            if sec not in c["cfg_prefix"] or sec not in c["fw_prefix"]:
                raise SchemaError(f"{where}: controller {u} has no cfg_prefix/fw_prefix for section [{sec}]")
    for name, c in ctls.items():
        mine = [k for k, p in params.items() if name in p["users"]]
        searched = {k for k in mine if params[k]["tune"] in ("log", "linear")}
        tuned = c["tuned"]
        bad = [t for t in tuned if t not in coords and t not in searched]
        if bad or len(set(tuned)) != len(tuned) or not searched <= set(tuned):
            raise SchemaError(f"{path}: [controller.{name}] tuned must list each of its searched parameters "
                              f"once (and coordinates): not searched {bad}, missing {sorted(searched - set(tuned))}")
    return ctls, params, coords


def users_expr(users, ctls):
    if set(users) == set(ctls):
        return "CTL_U_ALL"
    return " | ".join(f"CTL_U_{u.upper()}" for u in users)


def member_of(key, p):
    return p.get("member", key.split(".", 1)[1])


def render(path, ctls, params):
    names = list(ctls)
    out = [f"/* Generated by firmware/tools/gen_schema.py from {os.path.relpath(path)}. Do not edit. */",
           "#ifndef CTL_SCHEMA_H", "#define CTL_SCHEMA_H", ""]

    def macro(name, rows):
        out.append(f"#define {name}(X) \\")
        out.extend(f"    X({r}) \\" for r in rows)
        out.append("")

    out.append("/* the controllers in order: the users bit of the n-th is 1 << n */")
    macro("CTL_SCHEMA_CONTROLLERS", [f'{n.upper()}, "{n}"' for n in names])
    out.append(f"#define CTL_SCHEMA_N_CONTROLLERS {len(names)}")
    for i, n in enumerate(names):
        out.append(f"#define CTL_U_{n.upper()} {1 << i}u")
    out.append(f"#define CTL_U_ALL {(1 << len(names)) - 1}u")
    out.append("")
    out.append("/* X(ID, \"section\", \"key\", lo, hi, users, TYPE): every parameter, in the schema's order */")
    rows = []
    for key, p in params.items():
        sec, k = key.split(".", 1)
        lo, hi = p["range"]
        rows.append(f'{p["id"]}, "{sec}", "{k}", {c_double(lo)}, {c_double(hi)}, {users_expr(p["users"], ctls)}, '
                    f'{TYPES[p.get("type", "real")]}')
    macro("CTL_SCHEMA_PARAMS", rows)
    for n, c in ctls.items():
        mine = [(k, p) for k, p in params.items() if n in p["users"]]
        fw = [(k, p) for k, p in mine if p.get("firmware", True)]
        out.append(f"/* {n}: its firmware page {c['page']} ({c['page_type']}), in id order:")
        out.append("   X(ID, \"name\", PAGE, page_type, member, TYPE, lo, hi, DEFAULT) */")
        def fw_row(key, p):
            sec = key.split(".", 1)[0]
            lo, hi = p["range"]
            dflt = f"ECU_DEF_{n.upper()}_{key.replace('.', '_').upper()}"
            return (f'{p["id"]}, "{n}.{key}", {c["page"]}, {c["page_type"]}, {c["fw_prefix"][sec]}{member_of(key, p)}, '
                    f'{TYPES[p.get("type", "real")]}, {c_double(lo)}, {c_double(hi)}, {dflt}')
        macro(f"CTL_SCHEMA_FW_{n.upper()}", [fw_row(k, p) for k, p in fw if p.get("fw_block", 1) == 1])
        out.append(f"/* {n}: its parameters of fw_block 2 (ids after all others), as above */")
        macro(f"CTL_SCHEMA_FW2_{n.upper()}", [fw_row(k, p) for k, p in fw if p.get("fw_block", 1) == 2])
        def field(k, p, f):
            return f'{c["cfg_prefix"][k.split(".", 1)[0]]}{f}'

        def typ(p):
            return TYPES[p.get("type", "real")]

        out.append(f"/* {n}: the field of {c['cfg_type']} each parameter sets: X(ID, TYPE, cfg_type, field) */")
        macro(f"CTL_SCHEMA_CFG_{n.upper()}",
              [f'{p["id"]}, {typ(p)}, {c["cfg_type"]}, {field(k, p, p["cfg"])}' for k, p in mine])
        out.append(f"/* {n}: the fields a parameter sets besides: X(ID, cfg_type, field) */")
        macro(f"CTL_SCHEMA_CFG_ALSO_{n.upper()}",
              [f'{p["id"]}, {c["cfg_type"]}, {field(k, p, f)}' for k, p in mine for f in p.get("cfg_also", [])])
        out.append(f"/* {n}: its parameters without a firmware id: X(ID, TYPE, cfg_type, field) */")
        macro(f"CTL_SCHEMA_SILONLY_{n.upper()}",
              [f'{p["id"]}, {typ(p)}, {c["cfg_type"]}, {field(k, p, p["cfg"])}'
               for k, p in mine if not p.get("firmware", True)])
    out.append("#endif /* CTL_SCHEMA_H */")
    return "\n".join(out) + "\n"


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    out_path, schema = argv[1], argv[2]
    try:
        ctls, params, _ = load(schema)
    except SchemaError as e:
        raise SystemExit(str(e)) from None
    text = render(schema, ctls, params)
    os.makedirs(os.path.dirname(out_path) or ".", exist_ok=True)
    with open(out_path + ".tmp", "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(out_path + ".tmp", out_path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
