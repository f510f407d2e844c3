"""A seeded mutator of parashock's inputs: bytes, lines, numbers, units, keys, encodings.

Every mutant is a pure function of its input bytes and its seed: ``mutate(data,
seed)`` gives the same bytes on every machine and every run (``random.Random``
seeded with a string), so a failing case is reproduced from the seed the test
prints::

    python tests/fuzz/mutate.py INPUT SEED OUT [--binary]

writes the mutant of INPUT for SEED (the test ids and messages carry it as
``target:seed``) to OUT and prints the operators applied.

Operators on text (``TEXT_OPERATORS``): lines deleted, duplicated, swapped and
reversed; bytes flipped; the file truncated; numbers replaced by NaN, inf, -inf, -1,
0, 1e308, 1e-320, text and the like; a column made constant or scaled to overflow;
units changed (``lbf`` -> ``furlong``, ``s`` -> ``degC``, ``m**``...) or dropped; header
keys (``# key: value``, ``key = value``, CSV header cells) dropped or doubled; CRLF,
lone CR, BOM, UTF-16, Latin-1, NUL; very long lines (200 kB); wrong delimiters and
decimal commas. ``BINARY_OPERATORS`` damage files that are not text (TDMS, xlsx,
HDF5): flips, truncation, chunks deleted, doubled or overwritten.
"""

from __future__ import annotations

import random
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = [
    "BINARY_OPERATORS",
    "LONG_LINE",
    "Mutant",
    "POISON_NUMBERS",
    "TEXT_OPERATORS",
    "UNIT_SWAPS",
    "mutate",
    "mutate_binary",
    "poison_number",
    "rng_for",
]

LONG_LINE = 200_000
"""Length of a very long line. [characters]"""

POISON_NUMBERS = (
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "-Infinity",
    "-1",
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e-320",
    "5e-324",
    "1e-300",
    "1e300",
    "1e12",
    "-1e12",
    "1e999",
    "abc",
    "",
    " ",
    "1,5",
    "0x1F",
    "1e",
    "--1",
    "1_000",
    "9" * 5000,  # beyond Python's integer-digit limit for int(str)
    "\u0661\u0662",  # Arabic-Indic digits
    "12:34:56",
    "None",
    "true",
)

UNIT_SWAPS = (
    "furlong",
    "degC",
    "kelvin",
    "m**",
    "**",
    "",
    " ",
    "in",
    "s",
    "ms",
    "lbf",
    "kg",
    "g",
    "ft/s",
    "1/s",
    "%",
    "m/0",
    "m**1e9",
    "lbf**1000",
    "1e308 lbf",
    "1e-320 s",
    "nan ft",
    "dimensionless",
    "counts",
    "mN",
    "Gauss",
    "\u00b0/1e7",
    "[",
    "]",
    "(",
    "ft ft",
    "ft^-1",
    "ft/(s*0)",
    "lb",
    "slug",
    "x" * 300,
)

_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?(?![\w.])")
_BRACKET_UNIT = re.compile(r"\[([^\[\]\n]*)\]|\(([^()\n]*)\)")
_VALUE_UNIT = re.compile(r"(\d)( +)([A-Za-z\u00b0\u00b5][\w/^*.\u00b0\u00b5-]*)")
_UNIT_WORD = re.compile(r"\b(lbf|lb|ft/s|fps|ft|s|in|deg|kg|m|N|g|counts|Hz|fps)\b")
_KEY_LINE = re.compile(r"^(?:#\s*[\w ]+:|\s*[\w.\"-]+\s*=|\[[\w.\"-]+\])", re.M)


@dataclass
class Mutant:
    """A mutated input and the operators that made it, in order."""

    data: bytes
    ops: list[str] = field(default_factory=list)

    def describe(self) -> str:
        return "; ".join(self.ops) or "unchanged"


def rng_for(seed) -> random.Random:
    """The generator of a seed: ``random.Random`` seeded with the seed's text."""
    return random.Random(f"parashock-fuzz:{seed}")


# ------------------------------------------------------------------------ helpers


def _decode(data: bytes) -> str:
    return data.decode("utf-8", errors="surrogateescape")


def _encode(text: str) -> bytes:
    return text.encode("utf-8", errors="surrogateescape")


def _lines(text: str) -> list[str]:
    return text.split("\n")


def _pick_span(rng: random.Random, n: int, most: int = 8) -> tuple[int, int]:
    start = rng.randrange(n)
    return start, min(n, start + rng.randint(1, most))


def poison_number(rng: random.Random) -> str:
    """One of :data:`POISON_NUMBERS`, or a random finite number of absurd size."""
    if rng.random() < 0.15:
        return f"{rng.choice((-1, 1)) * rng.random():.3g}e{rng.randint(-330, 310)}"
    return rng.choice(POISON_NUMBERS)


def _csv_rows(text: str) -> list[int]:
    """Indices of the lines that look like delimited data rows."""
    lines = _lines(text)
    return [
        i
        for i, line in enumerate(lines)
        if line.strip() and not line.lstrip().startswith("#") and _NUMBER.search(line)
    ]


def _delimiter(line: str) -> str:
    counts = {d: line.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=counts.get)
    return best if counts[best] else " "


# ----------------------------------------------------------------- text operators


def op_delete_lines(rng, text):
    lines = _lines(text)
    a, b = _pick_span(rng, len(lines), 3 if rng.random() < 0.7 else 50)
    del lines[a:b]
    return "\n".join(lines), f"lines {a + 1}-{b} deleted"


def op_duplicate_lines(rng, text):
    lines = _lines(text)
    a, b = _pick_span(rng, len(lines), 4)
    times = rng.choice((1, 1, 2, 50))
    lines[b:b] = lines[a:b] * times
    return "\n".join(lines), f"lines {a + 1}-{b} duplicated x{times}"


def op_swap_lines(rng, text):
    lines = _lines(text)
    if len(lines) < 2:
        return text, "swap (one line)"
    i, j = rng.sample(range(len(lines)), 2)
    lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines), f"lines {i + 1} and {j + 1} swapped"


def op_reverse_block(rng, text):
    lines = _lines(text)
    a, b = _pick_span(rng, len(lines), 30)
    lines[a:b] = lines[a:b][::-1]
    return "\n".join(lines), f"lines {a + 1}-{b} reversed"


def op_flip_bytes(rng, text):
    data = bytearray(_encode(text))
    if not data:
        return text, "flip (empty)"
    k = rng.choice((1, 1, 2, 4, 16))
    where = []
    for _ in range(k):
        i = rng.randrange(len(data))
        data[i] ^= 1 << rng.randrange(8)
        where.append(i)
    return _decode(bytes(data)), f"bits flipped at bytes {where[:4]}"


def op_random_bytes(rng, text):
    data = bytearray(_encode(text))
    i = rng.randrange(len(data) + 1)
    junk = bytes(rng.randrange(256) for _ in range(rng.randint(1, 12)))
    data[i:i] = junk
    return _decode(bytes(data)), f"{len(junk)} random bytes inserted at {i}"


def op_truncate(rng, text):
    data = _encode(text)
    n = len(data)
    cut = rng.choice((0, 1, rng.randrange(n + 1), rng.randrange(n + 1), max(0, n - 3)))
    return _decode(data[:cut]), f"truncated to {cut} of {n} bytes"


def op_number(rng, text):
    matches = list(_NUMBER.finditer(text))
    if not matches:
        return text, "number (none)"
    k = rng.choice((1, 1, 1, 2, 3))
    chosen = sorted(rng.sample(matches, min(k, len(matches))), key=lambda m: -m.start())
    done = []
    for m in chosen:
        value = poison_number(rng)
        text = text[: m.start()] + value + text[m.end() :]
        done.append(f"{m.group()!r}->{value[:20]!r}")
    return text, "numbers " + ", ".join(done)


def op_header_number(rng, text):
    """A number in a header line (``# key: value``, ``key = "value"``) poisoned."""
    lines = _lines(text)
    keyed = [i for i, line in enumerate(lines) if _KEY_LINE.match(line)]
    keyed = [i for i in keyed if _NUMBER.search(lines[i])]
    if not keyed:
        return op_number(rng, text)
    i = rng.choice(keyed)
    matches = list(_NUMBER.finditer(lines[i]))
    m = rng.choice(matches)
    value = poison_number(rng)
    lines[i] = lines[i][: m.start()] + value + lines[i][m.end() :]
    return "\n".join(lines), f"line {i + 1}: {m.group()!r}->{value[:20]!r}"


def op_column(rng, text):
    """A data column made constant, scaled to overflow, negated, or one cell spiked."""
    lines = _lines(text)
    rows = _csv_rows(text)
    if len(rows) < 2:
        return op_number(rng, text)
    delimiter = _delimiter(lines[rows[-1]])
    width = len(lines[rows[-1]].split(delimiter))
    column = rng.randrange(width)
    how = rng.choice(("constant", "zero", "scale", "negate", "spike", "spike"))
    spike = rng.randrange(len(rows))
    for n, i in enumerate(rows):
        cells = lines[i].split(delimiter)
        if column >= len(cells):
            continue
        cell = cells[column].strip()
        if not _NUMBER.fullmatch(cell):
            continue
        if how == "constant":
            first = lines[rows[0]].split(delimiter)
            cells[column] = first[column] if column < len(first) else "1"
        elif how == "zero":
            cells[column] = "0"
        elif how == "scale":
            cells[column] = f"{cell}e300" if "e" not in cell.lower() else "1e308"
        elif how == "negate":
            cells[column] = cell[1:] if cell.startswith("-") else "-" + cell
        elif n == spike:
            cells[column] = rng.choice(("1e300", "-1e300", "1e308", "1e-320", "nan"))
        lines[i] = delimiter.join(cells)
    return "\n".join(lines), f"column {column + 1} {how}"


def op_unit(rng, text):
    """A unit changed to another or to nonsense, or dropped."""
    choices = []
    for m in _BRACKET_UNIT.finditer(text):
        g = 1 if m.group(1) is not None else 2
        choices.append((m.start(g), m.end(g), m.start(), m.end()))
    for m in _VALUE_UNIT.finditer(text):
        choices.append((m.start(3), m.end(3), m.start(2), m.end(3)))
    if not choices:
        return op_number(rng, text)
    start, end, whole_start, whole_end = rng.choice(choices)
    old = text[start:end]
    if rng.random() < 0.2:  # dropped, with its brackets or the space before it
        return text[:whole_start] + text[whole_end:], f"unit {old!r} dropped"
    new = rng.choice(UNIT_SWAPS)
    return text[:start] + new + text[end:], f"unit {old!r}->{new[:20]!r}"


def op_unit_word(rng, text):
    """Every occurrence of one unit word replaced (``lbf`` -> ``furlong``...)."""
    words = sorted({m.group() for m in _UNIT_WORD.finditer(text)})
    if not words:
        return op_unit(rng, text)
    old = rng.choice(words)
    new = rng.choice(("furlong", "degC", "m**", "kg", "s", "", "lbf", "in", "Hz"))
    return re.sub(rf"\b{re.escape(old)}\b", new, text), f"unit word {old!r}->{new!r}"


def op_key(rng, text):
    """A header key line dropped or doubled (the copy's value changed or kept)."""
    lines = _lines(text)
    keyed = [i for i, line in enumerate(lines) if _KEY_LINE.match(line)]
    if not keyed:
        return op_header_cell(rng, text)
    i = rng.choice(keyed)
    how = rng.choice(("dropped", "doubled", "doubled, other value", "key renamed"))
    if how == "dropped":
        del lines[i]
    elif how == "doubled":
        lines.insert(i + 1, lines[i])
    elif how == "key renamed":
        lines[i] = re.sub(r"\w+", lambda m: m.group().upper(), lines[i], count=1)
    else:
        lines.insert(i + 1, _NUMBER.sub(lambda m: poison_number(rng), lines[i]))
    return "\n".join(lines), f"key line {i + 1} {how}"


def op_header_cell(rng, text):
    """A cell of the first table row (the column header) dropped, doubled or renamed."""
    lines = _lines(text)
    heads = [i for i, line in enumerate(lines) if line.strip() and not line.startswith("#")]
    if not heads:
        return text, "header cell (none)"
    i = heads[0]
    delimiter = _delimiter(lines[i])
    cells = lines[i].split(delimiter)
    k = rng.randrange(len(cells))
    how = rng.choice(("dropped", "doubled", "renamed", "emptied"))
    if how == "dropped":
        del cells[k]
    elif how == "doubled":
        cells.insert(k, cells[k])
    elif how == "renamed":
        cells[k] = rng.choice(
            ("time [s]", "force [lbf]", "x", "T", "frame", "log", "\ufeff")
        )
    else:
        cells[k] = ""
    lines[i] = delimiter.join(cells)
    return "\n".join(lines), f"header cell {k + 1} {how}"


def op_crlf(rng, text):
    how = rng.choice(("CRLF", "CR", "mixed"))
    if how == "CRLF":
        return text.replace("\n", "\r\n"), "CRLF line ends"
    if how == "CR":
        return text.replace("\n", "\r"), "CR line ends"
    lines = _lines(text)
    return "".join(s + rng.choice(("\n", "\r\n", "\r")) for s in lines), "mixed line ends"


def op_nul(rng, text):
    how = rng.choice(("one", "many", "between"))
    if how == "between" and len(text) < 200_000:
        return "\x00".join(text), "NUL between every character"
    data = list(text)
    for _ in range(1 if how == "one" else 32):
        data.insert(rng.randrange(len(data) + 1), "\x00")
    return "".join(data), f"NUL bytes ({how})"


def op_latin1(rng, text):
    data = list(text)
    for _ in range(rng.randint(1, 5)):
        data.insert(
            rng.randrange(len(data) + 1), rng.choice(("\udcb0", "\udce9", "\udcff"))
        )
    return "".join(data), "Latin-1 bytes inserted"


def op_long_line(rng, text):
    lines = _lines(text)
    unit = rng.choice(("1", "1,", "1;", "1\t", "1 ", "a", "[(", "x,", "#", "# k: ", "9."))
    n = LONG_LINE // len(unit)
    how = rng.choice(("inserted", "inserted", "appended", "only line"))
    i = rng.randrange(len(lines) + 1)
    if how == "only line":
        return unit * n, f"one line of {len(unit) * n} chars ({unit!r})"
    if how == "appended" and lines:
        i = min(i, len(lines) - 1)
        lines[i] = lines[i] + unit * n
    else:
        lines.insert(i, unit * n)
    return "\n".join(lines), f"line {i + 1}: {len(unit) * n} chars {how} ({unit!r})"


def op_delimiter(rng, text):
    old = _delimiter(text.split("\n", 12)[-1] if "\n" in text else text)
    new = rng.choice([d for d in (",", ";", "\t", " ", "|", ", ", ",,") if d != old])
    if rng.random() < 0.3:  # one line only
        lines = _lines(text)
        i = rng.randrange(len(lines))
        lines[i] = lines[i].replace(old, new)
        return "\n".join(lines), f"line {i + 1}: delimiter {old!r}->{new!r}"
    return text.replace(old, new), f"delimiter {old!r}->{new!r}"


def op_decimal_comma(rng, text):
    return re.sub(r"(\d)\.(\d)", r"\1,\2", text), "decimal commas"


TEXT_OPERATORS: dict[str, tuple[Callable, float]] = {
    "delete_lines": (op_delete_lines, 1.0),
    "duplicate_lines": (op_duplicate_lines, 1.0),
    "swap_lines": (op_swap_lines, 1.0),
    "reverse_block": (op_reverse_block, 0.4),
    "flip_bytes": (op_flip_bytes, 1.0),
    "random_bytes": (op_random_bytes, 0.4),
    "truncate": (op_truncate, 0.8),
    "number": (op_number, 2.5),
    "header_number": (op_header_number, 2.0),
    "column": (op_column, 1.2),
    "unit": (op_unit, 1.5),
    "unit_word": (op_unit_word, 0.6),
    "key": (op_key, 1.2),
    "header_cell": (op_header_cell, 0.8),
    "crlf": (op_crlf, 0.4),
    "nul": (op_nul, 0.4),
    "latin1": (op_latin1, 0.4),
    "long_line": (op_long_line, 0.35),
    "delimiter": (op_delimiter, 0.6),
    "decimal_comma": (op_decimal_comma, 0.3),
}

# applied to the bytes after the text operators: they change what the text is
_ENCODINGS = ("BOM", "UTF-16", "UTF-16-LE", "UTF-16-BE", "Latin-1")


def _encode_as(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    how = rng.choice(_ENCODINGS)
    text = _decode(data)
    if how == "BOM":
        return b"\xef\xbb\xbf" + data, "UTF-8 BOM"
    codec = {"UTF-16": "utf-16", "UTF-16-LE": "utf-16-le", "UTF-16-BE": "utf-16-be"}
    if how in codec:
        return text.encode(codec[how], errors="surrogatepass"), f"encoded {how}"
    return text.encode("latin-1", errors="replace"), "encoded Latin-1"


def mutate(data: bytes, seed, *, ops: int | None = None, only=None) -> Mutant:
    """A text mutant of ``data``: 1-3 operators (``ops``), maybe a re-encoding.

    Parameters
    ----------
    data : bytes
        The valid input.
    seed : int or str
        Everything random follows from it.
    ops : int, optional
        How many text operators (default: 1, 2 or 3, by the seed).
    only : sequence of str, optional
        Names of :data:`TEXT_OPERATORS` to draw from (default: all).
    """
    rng = rng_for(seed)
    names = [n for n in TEXT_OPERATORS if only is None or n in only]
    weights = [TEXT_OPERATORS[n][1] for n in names]
    count = ops if ops is not None else rng.choice((1, 1, 1, 2, 2, 3))
    text = _decode(data)
    applied = []
    for _ in range(count):
        name = rng.choices(names, weights)[0]
        if not text and name not in ("random_bytes", "long_line", "nul"):
            continue
        text, what = TEXT_OPERATORS[name][0](rng, text)
        applied.append(what)
    out = _encode(text)
    if only is None and rng.random() < 0.08:
        out, what = _encode_as(rng, out)
        applied.append(what)
    return Mutant(out, applied)


# --------------------------------------------------------------- binary operators


def bop_flip(rng, data: bytearray):
    k = rng.choice((1, 4, 16, 64))
    for _ in range(k):
        i = rng.randrange(len(data))
        data[i] ^= 1 << rng.randrange(8)
    return data, f"{k} bits flipped"


def bop_truncate(rng, data: bytearray):
    cut = rng.choice((0, 16, rng.randrange(len(data)), rng.randrange(len(data))))
    return data[:cut], f"truncated to {cut} of {len(data)} bytes"


def bop_delete(rng, data: bytearray):
    a = rng.randrange(len(data))
    b = min(len(data), a + rng.choice((1, 8, 64, 512)))
    del data[a:b]
    return data, f"bytes {a}-{b} deleted"


def bop_duplicate(rng, data: bytearray):
    a = rng.randrange(len(data))
    b = min(len(data), a + rng.choice((4, 64, 1024)))
    data[b:b] = data[a:b]
    return data, f"bytes {a}-{b} doubled"


def bop_overwrite(rng, data: bytearray):
    a = rng.randrange(len(data))
    n = rng.choice((1, 4, 8, 32))
    fill = rng.choice((b"\x00", b"\xff", b"\x7f", None))
    for i in range(a, min(len(data), a + n)):
        data[i] = fill[0] if fill else rng.randrange(256)
    return data, f"bytes {a}-{a + n} overwritten ({fill!r})"


BINARY_OPERATORS: dict[str, Callable] = {
    "flip": bop_flip,
    "truncate": bop_truncate,
    "delete": bop_delete,
    "duplicate": bop_duplicate,
    "overwrite": bop_overwrite,
}


def mutate_binary(data: bytes, seed, *, ops: int | None = None) -> Mutant:
    """A damaged copy of a binary file (TDMS, xlsx, HDF5): 1-3 byte operators."""
    rng = rng_for(seed)
    out = bytearray(data)
    applied = []
    for _ in range(ops if ops is not None else rng.choice((1, 1, 2, 3))):
        if not out:
            break
        name = rng.choice(tuple(BINARY_OPERATORS))
        out, what = BINARY_OPERATORS[name](rng, out)
        applied.append(what)
    return Mutant(bytes(out), applied)


# ------------------------------------------------------ structured file formats

_PLAIN_NUMBER = re.compile(r"^[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?$")


def mutate_rows(rows: list[list], seed) -> tuple[list[list], list[str]]:
    """A worksheet's rows mutated as tab-delimited text, then split again.

    Cells that read as plain numbers become floats again (a worksheet's numbers);
    the rest are text cells.
    """
    text = "\n".join("\t".join("" if v is None else str(v) for v in row) for row in rows)
    mutant = mutate(_encode(text), seed)
    out = []
    for line in _decode(mutant.data).split("\n"):
        cells = []
        for cell in line.split("\t"):
            if _PLAIN_NUMBER.match(cell.strip()):
                cells.append(float(cell))
            else:
                cells.append(cell or None)
        out.append(cells)
    return out, mutant.ops


def mutate_channels(channels: list[dict], seed) -> tuple[list[dict], list[str]]:
    """TDMS channels (``group``, ``name``, ``data``, ``properties``) mutated.

    Samples poisoned (NaN, inf, 1e308, 1e-320), made constant, cut short or
    emptied; the unit or the waveform timing (``wf_increment``, ``wf_start_offset``)
    changed or dropped; a channel renamed, dropped or doubled at another length.
    """
    import numpy as np

    rng = rng_for(seed)
    channels = [
        {**c, "data": np.array(c["data"], dtype=float), "properties": dict(c["properties"])}
        for c in channels
    ]
    ops = []
    for _ in range(rng.choice((1, 1, 2, 3))):
        c = rng.choice(channels)
        how = rng.choice(
            (
                "poison",
                "poison",
                "constant",
                "short",
                "scale",
                "unit",
                "unit",
                "increment",
                "increment",
                "offset",
                "rename",
                "drop",
                "extra",
            )
        )
        data = c["data"]
        if how == "poison" and data.size:
            value = rng.choice((np.nan, np.inf, -np.inf, 1e308, -1e308, 1e-320, 1e300))
            for _ in range(rng.choice((1, 1, 5, 500))):
                data[rng.randrange(data.size)] = value
            ops.append(f"{c['name']}: samples set to {value!r}")
        elif how == "constant":
            c["data"] = np.full(data.size, data[0] if data.size else 0.0)
            ops.append(f"{c['name']}: constant")
        elif how == "short":
            n = rng.choice((0, 1, 2, 5, max(0, data.size // 10)))
            c["data"] = data[:n]
            ops.append(f"{c['name']}: {n} samples kept")
        elif how == "scale":
            with np.errstate(all="ignore"):  # inf times 0 is the mutant's business
                c["data"] = data * rng.choice((1e300, -1.0, 0.0, 1e-300))
            ops.append(f"{c['name']}: scaled")
        elif how == "unit":
            new = rng.choice((*UNIT_SWAPS, None))
            if new is None:
                c["properties"].pop("unit_string", None)
            else:
                c["properties"]["unit_string"] = new
            ops.append(f"{c['name']}: unit_string -> {new!r}")
        elif how in ("increment", "offset"):
            key = "wf_increment" if how == "increment" else "wf_start_offset"
            new = rng.choice(
                (0.0, -1.0, np.nan, np.inf, 1e308, 1e-320, 5e-324, None, "abc")
            )
            if new is None:
                c["properties"].pop(key, None)
            else:
                c["properties"][key] = new
            ops.append(f"{c['name']}: {key} -> {new!r}")
        elif how == "rename":
            c["name"] = rng.choice(("", "Time", "x" * 300, "Riser/Riser", "F [lbf]"))
            ops.append(f"channel renamed {c['name'][:20]!r}")
        elif how == "drop" and len(channels) > 1:
            channels.remove(c)
            ops.append(f"{c['name']}: dropped")
        else:
            extra = {
                "group": c["group"],
                "name": c["name"] + "2",
                "data": data[: max(0, data.size - rng.choice((0, 1, 7)))].copy(),
                "properties": dict(c["properties"]),
            }
            channels.append(extra)
            ops.append(f"{c['name']}: doubled ({extra['data'].size} samples)")
    return channels, ops


def mutate_h5(path, seed) -> list[str]:
    """A parashock HDF5 dataset damaged in place, through h5py: a record's header or
    column attribute mutated as text, samples poisoned, a dataset or attribute
    deleted, the format attribute changed."""
    import h5py
    import numpy as np

    rng = rng_for(seed)
    ops = []
    with h5py.File(path, "r+") as h5:
        groups = [h5["records"][k] for k in h5.get("records", {})]
        groups += [h5["matrices"][k] for k in h5.get("matrices", {})]
        for _ in range(rng.choice((1, 1, 2))):
            g = rng.choice(groups)
            how = rng.choice(
                ("attr", "attr", "attr", "samples", "samples", "delete", "format")
            )
            if how == "format":
                h5.attrs["format"] = rng.choice(("", "parashock dataset v2", "x" * 1000))
                ops.append("format attribute changed")
            elif how == "attr":
                names = list(g.attrs)
                name = rng.choice(names)
                value = g.attrs[name]
                text = value.decode() if isinstance(value, bytes) else str(value)
                mutant = mutate(_encode(text), f"{seed}:{len(ops)}")
                # HDF5 strings hold no NUL: such a byte becomes a question mark
                text = _decode(mutant.data).replace("\x00", "?")
                g.attrs[name] = text.encode("utf-8", "replace")
                ops.append(f"{g.name} attribute {name}: {mutant.describe()}")
            else:
                datasets = [k for k in g if isinstance(g[k], h5py.Dataset)]
                name = rng.choice(datasets)
                if how == "delete":
                    del g[name]
                    ops.append(f"{g.name}/{name} deleted")
                    continue
                data = g[name][()]
                if data.dtype.kind != "f" or not data.size:
                    continue
                value = rng.choice((np.nan, np.inf, -np.inf, 1e308, -1e308, 1e-320, -1.0))
                for _ in range(rng.choice((1, 3, data.size))):
                    data[rng.randrange(data.size)] = value
                g[name][...] = data
                ops.append(f"{g.name}/{name}: samples set to {value!r}")
    return ops


def main(argv: list[str]) -> int:
    """``python tests/fuzz/mutate.py INPUT SEED OUT [--binary]``: write one mutant."""
    args = [a for a in argv if a != "--binary"]
    if len(args) != 3:
        print(
            "usage: python tests/fuzz/mutate.py INPUT SEED OUT [--binary]", file=sys.stderr
        )
        return 2
    source, seed, out = args
    with open(source, "rb") as fh:
        data = fh.read()
    mutant = (mutate_binary if "--binary" in argv else mutate)(data, seed)
    with open(out, "wb") as fh:
        fh.write(mutant.data)
    print(mutant.describe())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
