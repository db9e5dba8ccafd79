"""The checks every name registry of the env (``references``, ``mechanisms``) makes at registration."""
from __future__ import annotations


def check_new_entry(what: str, name, obj, table: dict, replace: bool, expected: str) -> None:
    """Refuse, with a ValueError naming the bad value, registering `obj` as `name` in `table` (a registry of
    `what`): a name that is not a non-empty string, an `obj` that is not callable (`expected` says what it
    should be), or a name already taken unless ``replace``."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"{what} name {name!r} must be a non-empty string")
    if not callable(obj):
        raise ValueError(f"{what} {name!r}: {obj!r} is not callable; expected {expected}")  # noqa: TRY004 (bad input is ValueError)
    if name in table and not replace:
        raise ValueError(f"{what} {name!r} is already registered (pass replace=True to replace it)")
