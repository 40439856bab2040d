"""Reading user files: UTF-8 text (a byte-order mark accepted) and YAML without duplicate keys.

Every reader of a file a user hands to neuroarm (config, sweep, arm, targets, controller.json)
goes through :func:`read_text`, and every YAML one through :func:`load_yaml`, so a file in
another encoding, a duplicate key or a YAML syntax error is one :class:`~neuroarm.errors.UserError`
naming the file (and line) wherever it is read.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from neuroarm.errors import UserError


def read_text(path: str | Path, kind: str) -> str:
    """The text of ``path`` decoded as UTF-8 (a leading byte-order mark dropped).

    ``kind`` names the file in the errors ("no such config file"); a missing, unreadable,
    non-UTF-8 or binary (NUL byte) file is a one-line UserError naming ``path``.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise UserError(f"{path}: no such {kind} file") from None
    except IsADirectoryError:
        raise UserError(f"{path}: is a directory, expected a {kind} file") from None
    except OSError as exc:
        raise UserError(f"{path}: cannot read {kind} file: {exc.strerror}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise UserError(f"{path}: not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x}); "
                        f"save the {kind} file as UTF-8") from None
    if "\x00" in text:
        raise UserError(f"{path}: contains a NUL byte at character {text.index(chr(0))}; expected a {kind} text file")
    return text


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (PyYAML keeps the last).

    Merge keys (``<<: *base``) may still be overridden by the mapping's own keys.
    """

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: SafeLoader's own error below names it
                    continue
                if duplicate:
                    raise yaml.constructor.ConstructorError("while constructing a mapping", node.start_mark,
                                                            f"duplicate key {key!r}", key_node.start_mark)
        return super().construct_mapping(node, deep)


def load_yaml(text: str, source: str | Path):
    """The YAML document in ``text`` (safe types only, no duplicate keys); a syntax error or
    duplicate key is a UserError naming ``source`` and the line."""
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}: " if mark is not None else ""
        what = exc.problem or exc.context or "syntax error"
        raise UserError(f"{source}: cannot parse YAML: {where}{what}") from None
    except yaml.YAMLError as exc:
        raise UserError(f"{source}: cannot parse YAML: {str(exc).splitlines()[0] if str(exc) else 'syntax error'}") from None
    except RecursionError:
        raise UserError(f"{source}: cannot parse YAML: nested too deeply") from None


def read_yaml(path: str | Path, kind: str):
    """The YAML document of the file ``path`` (see :func:`read_text` and :func:`load_yaml`)."""
    return load_yaml(read_text(path, kind), path)
