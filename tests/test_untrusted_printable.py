"""``untrusted.printable``: what a terminal shows of a student's name cannot be forged by another name."""

from lecture12.untrusted import printable


def test_a_surrogate_and_a_name_spelling_its_escape_print_differently():
    assert printable("a\udcffb") == "a\\udcffb"  # a byte that is not UTF-8, as os.fsdecode gives it
    assert printable("a\\udcffb") == "a\\\\udcffb"  # a name that spells the escape out
    assert printable(b"\xff") == "\\udcff"
    assert printable("\x1b]52;c;eA==\x07 ok\r") == "\\x1b]52;c;eA==\\x07 ok\\x0d"
