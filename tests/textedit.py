"""Edits of a test's TOML text that cannot silently do nothing."""


def replaced(text: str, *pairs: tuple[str, str]) -> str:
    """``text`` with each (old, new) replaced, each ``old`` required to occur exactly once (a
    str.replace whose text changed would otherwise leave the file as it was, and the test
    would test something else)."""
    for old, new in pairs:
        count = text.count(old)
        assert count == 1, f"{old!r} occurs {count} times in the text to edit, not once"
        text = text.replace(old, new)
    return text
