"""The bytes of a model file as TOML text: UTF-8 only, nesting bounded, each fault one line.

:func:`decode` turns the bytes into text (a UTF-8 byte-order mark is accepted and dropped; any
byte that is not UTF-8 is refused with its offset and line, with the likely cause: a gzip file, a
UTF-16 file, a Latin-1 character); :func:`check_nesting` refuses arrays and inline tables nested
deeper than :data:`MAX_DEPTH` before the TOML parser recurses into them.
"""

from __future__ import annotations

from acoustics_casadi.config.errors import ConfigError

__all__ = ["MAX_DEPTH", "decode", "check_nesting"]

#: The deepest nesting of arrays and inline tables a model file may have (the deepest key of the
#: schema, ``[robustness] obstacles``, needs 3).
MAX_DEPTH = 16

_BOM = b"\xef\xbb\xbf"


def _line_of(data: bytes, offset: int) -> int:
    return data.count(b"\n", 0, offset) + 1


def decode(data: bytes, source: str) -> str:
    """The text of a model file's bytes.

    Parameters
    ----------
    data : bytes
        The file's content.
    source : str
        How messages name the file.

    Raises
    ------
    ConfigError
        A byte that is not UTF-8 (the message gives its offset, line and the likely cause), or a
        NUL byte (UTF-16 text or a binary file).
    """
    if data.startswith(_BOM):
        data = data[len(_BOM):]
    if data.startswith(b"\x1f\x8b"):
        raise ConfigError(f"{source}, line 1: the file is gzip-compressed (bytes 0x1f 0x8b at "
                          f"offset 0), not TOML text: decompress it (gunzip) and give the .toml")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(f"{source}, line 1: the file is UTF-16 text (byte-order mark at offset "
                          f"0): save it as UTF-8")
    nul = data.find(b"\x00")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        if 0 <= nul < exc.start:
            raise _nul(data, nul, source) from None
        byte = data[exc.start]
        raise ConfigError(f"{source}, line {_line_of(data, exc.start)}: byte 0x{byte:02x} at "
                          f"offset {exc.start} is not UTF-8 (a model file is UTF-8 text; a "
                          f"character saved as Latin-1 or Windows-1252?): save the file as "
                          f"UTF-8") from None
    if nul >= 0:
        raise _nul(data, nul, source)
    return text


def _nul(data: bytes, offset: int, source: str) -> ConfigError:
    return ConfigError(f"{source}, line {_line_of(data, offset)}: NUL byte at offset {offset}: "
                       f"the file is binary or UTF-16 text, not UTF-8 TOML: save it as UTF-8")


def check_nesting(text: str, source: str) -> None:
    """Refuse arrays and inline tables nested deeper than :data:`MAX_DEPTH` (by line).

    Brackets inside strings and comments do not count; a string that is not closed ends the scan
    (the TOML parser reports it).

    Raises
    ------
    ConfigError
        ``source, line N: arrays or inline tables nested D deep ...``.
    """
    depth, line, i, n = 0, 1, 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
        elif ch == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif ch in "\"'":
            quote = text[i:i + 3] if text[i:i + 3] in ('"""', "'''") else ch
            j = i + len(quote)
            while True:
                k = text.find(quote, j)
                if k < 0:
                    return
                if ch == '"' and _escaped(text, k):
                    j = k + 1
                    continue
                break
            if len(quote) == 1 and "\n" in text[i:k]:
                return                                   # an unclosed basic string: the parser
            line += text.count("\n", i, k)
            i = k + len(quote)
            continue
        elif ch in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                raise ConfigError(f"{source}, line {line}: arrays or inline tables nested more "
                                  f"than {MAX_DEPTH} deep: no key of a model file needs more "
                                  f"than 3 levels; remove the extra brackets")
        elif ch in "]}":
            depth = max(depth - 1, 0)
        i += 1


def _escaped(text: str, k: int) -> bool:
    """The quote at ``k`` is preceded by an odd number of backslashes."""
    b = 0
    while k - b - 1 >= 0 and text[k - b - 1] == "\\":
        b += 1
    return b % 2 == 1
