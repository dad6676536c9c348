"""The check of :mod:`swarmhunt.messages` against the wire contract of the Rust code.

``python -m swarmhunt.wire CONTRACT.json`` (or ``-`` for stdin, e.g. from ``swarmhunt wire
--json``) prints every difference and exits 1 if there is one. A run's join.json carries the
contract of the build that runs it; :class:`swarmhunt.Hunter` checks it before it opens a
service, so a mismatch is named instead of iceoryx2's bare ``IncompatibleTypes``.
"""

import ctypes
import json
import sys

from . import messages

_SCALARS = {
    ctypes.c_uint8: "u8",
    ctypes.c_uint32: "u32",
    ctypes.c_uint64: "u64",
    ctypes.c_double: "f64",
}


def spelling(t):
    """A ctypes type as Rust spells it: ``u32``, ``[f64; 3]``, ``[SensedUav; 65]``."""
    if isinstance(t, type) and issubclass(t, ctypes.Array):
        return f"[{spelling(t._type_)}; {t._length_}]"
    if isinstance(t, type) and issubclass(t, ctypes.Structure):
        return t.__name__
    for c, name in _SCALARS.items():
        if t is c or (ctypes.sizeof(t) == ctypes.sizeof(c) and t.__name__ == c.__name__):
            return name
    return t.__name__


def describe(cls):
    """``cls``'s layout in the contract's form."""
    return {
        "rust": cls.__name__,
        "type_name": cls.type_name(),
        "size": ctypes.sizeof(cls),
        "align": ctypes.alignment(cls),
        "fields": [
            {
                "name": name,
                "offset": getattr(cls, name).offset,
                "size": getattr(cls, name).size,
                "type": spelling(t),
            }
            for name, t in cls._fields_
        ],
    }


def check(contract):
    """Every difference between these messages and ``contract`` (a parsed ``swarmhunt wire
    --json``), one line each; empty when they agree."""
    problems = []
    ours = {cls.__name__: describe(cls) for cls in messages.MESSAGES}
    theirs = {m["rust"]: m for m in contract.get("messages", [])}
    for name in sorted(set(ours) - set(theirs)):
        problems.append(f"{name}: defined here, not in the contract")
    for name in sorted(set(theirs) - set(ours)):
        problems.append(f"{name}: in the contract, not defined here")
    for name in sorted(set(ours) & set(theirs)):
        problems += _compare(name, ours[name], theirs[name])
    for key, value in sorted(contract.get("constants", {}).items()):
        if messages.CONSTANTS.get(key) != value:
            problems.append(
                f"constant {key}: {messages.CONSTANTS.get(key)} here, {value} in the contract"
            )
    return problems


def _compare(name, ours, theirs):
    out = []
    for key in ("type_name", "size", "align"):
        if ours[key] != theirs[key]:
            out.append(f"{name}: {key} {ours[key]!r} here, {theirs[key]!r} in the contract")
    mine = [(f["name"], f["offset"], f["size"], f["type"]) for f in ours["fields"]]
    rust = [(f["name"], f["offset"], f["size"], f["type"]) for f in theirs["fields"]]
    for i in range(max(len(mine), len(rust))):
        a = mine[i] if i < len(mine) else None
        b = rust[i] if i < len(rust) else None
        if a != b:
            out.append(f"{name}: field {i}: {_field(a)} here, {_field(b)} in the contract")
    return out


def _field(f):
    if f is None:
        return "none"
    name, offset, size, ty = f
    return f"{name}: {ty} at {offset} ({size} bytes)"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m swarmhunt.wire CONTRACT.json|-", file=sys.stderr)
        return 2
    text = sys.stdin.read() if argv[0] == "-" else open(argv[0], encoding="utf-8").read()
    contract = json.loads(text)
    # A run's join.json holds the contract under "wire".
    contract = contract.get("wire", contract)
    problems = check(contract)
    for p in problems:
        print(p)
    if problems:
        return 1
    print(f"{len(messages.MESSAGES)} messages and {len(messages.CONSTANTS)} constants agree")
    return 0


if __name__ == "__main__":
    sys.exit(main())
