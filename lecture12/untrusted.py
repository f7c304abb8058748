"""Text that came from a student, made safe for every place it lands.

A student controls their file names, their hub user name, what their code prints and raises, and every
byte their sandbox sends back. Such text is data: it is made valid UTF-8, capped, and escaped for the
format it lands in, so it can never end or start a structure there (a terminal's escape sequence, a CSV
formula, a Markdown fence or heading, a record's line). Each writer calls the one function for its format;
nothing here imports anything of the package.
"""

from __future__ import annotations

import re

__all__ = [
    "CELL_LIMIT",
    "MESSAGE_LIMIT",
    "cap",
    "csv_cell",
    "markdown_block",
    "markdown_inline",
    "printable",
    "valid_utf8",
]

#: characters of one message (a checker's feedback, an exception's text) kept from a student's run
MESSAGE_LIMIT = 8_000
#: characters of one spreadsheet cell (Excel's own limit is 32,767)
CELL_LIMIT = 2_000
#: what a spreadsheet runs when a cell starts with it (OWASP's CSV injection list), and line breaks
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n", "\uff1d", "\uff0b", "\uff0d", "\uff20")


def valid_utf8(text) -> str:
    r"""Return ``text`` as a str that encodes as UTF-8: lone surrogates become ``\udXXX`` escapes.

    Bytes are decoded as UTF-8 with the same escapes for what does not decode; anything else is ``str()``-ed
    (a failing ``__str__`` gives ``<unprintable>``).
    """
    if isinstance(text, bytes | bytearray):
        text = bytes(text).decode("utf-8", "backslashreplace")
    elif not isinstance(text, str):
        try:
            text = str(text)
        except Exception:  # noqa: BLE001 - a student's object may raise anything
            return "<unprintable>"
    if type(text) is not str:  # a str subclass of the student's
        text = str.__str__(text)
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        return text.encode("utf-8", "backslashreplace").decode("utf-8")


def cap(text, limit: int = MESSAGE_LIMIT) -> str:
    """Return valid UTF-8 ``text`` of at most about ``limit`` characters, saying how much was cut."""
    if limit < 1:
        raise ValueError(f"limit must be at least 1, got {limit!r}")
    text = valid_utf8(text)
    if len(text) <= limit:
        return text
    return f"{text[:limit]} [... {len(text) - limit} more characters not shown]"


def _escape_char(char: str) -> str:
    code = ord(char)
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


#: C0 and C1 controls, DEL, line and paragraph separators, bidirectional overrides and isolates
_UNPRINTABLE = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u200e\u200f\u202a-\u202e\u2066-\u2069\ufeff]")


def printable(text, limit: int = 500) -> str:
    r"""Return ``text`` for a terminal or a log line: one line, no escape sequence, valid UTF-8, capped.

    Control characters (an ANSI escape, a carriage return, an OSC 52 clipboard write), line separators,
    bidirectional overrides and lone surrogates are shown as Python-style escapes (``\x1b``); a
    backslash of the text is doubled first, so an escape cannot be forged (a file name that is not UTF-8
    shows as ``\udcff``, one literally named so as ``\\udcff``).
    """
    if isinstance(text, bytes | bytearray):
        text = bytes(text).decode("utf-8", "surrogateescape")
    elif type(text) is not str:
        text = valid_utf8(text)
    return cap(_controls_escaped(valid_utf8(text.replace("\\", "\\\\"))), limit)


def _controls_escaped(text: str) -> str:
    return _UNPRINTABLE.sub(lambda match: _escape_char(match.group()), text)


def csv_cell(value, limit: int = CELL_LIMIT) -> str:
    """Return ``value`` as a spreadsheet cell that no spreadsheet runs.

    A leading ``= + - @``, tab or CR gets a ``'`` before it (OWASP's advice), and the text is valid UTF-8
    and capped. A number given as int or float is written as it is (``-1`` stays a number).
    """
    if isinstance(value, int | float) and not isinstance(value, bool):
        return f"{value:g}"
    text = cap(value, limit)
    stripped = text.lstrip(" ")
    if stripped.startswith(_FORMULA_START):
        return "'" + text
    return text


def markdown_block(text, limit: int = MESSAGE_LIMIT) -> str:
    """Return ``text`` as a fenced Markdown code block that no content can close or escape.

    The fence is one backtick longer than the longest run of backticks inside (CommonMark closes a
    fence only with one at least as long), so nothing in the text becomes a heading, a link or an image.
    """
    body = cap(text, limit).replace("\r", "\\r")
    longest = max((len(run) for run in re.findall(r"`+", body)), default=0)
    fence = "`" * max(3, longest + 1)
    return f"{fence}text\n{body}\n{fence}"


#: what starts or shapes Markdown inline: escaped with a backslash
_MARKDOWN_PUNCTUATION = re.compile(r"([\\`*_{}\[\]()<>#+\-.!|~=&:\"'])")


def markdown_inline(text, limit: int = 200) -> str:
    """Return ``text`` for a Markdown heading or sentence: one line, every markup character escaped."""
    text = cap(_controls_escaped(valid_utf8(text)), limit)
    return _MARKDOWN_PUNCTUATION.sub(r"\\\1", text)
