"""Keys that were renamed keep working under their old name for a while, and say so.

A renamed constructor parameter (a segmenter's, a dataset's) stays a parameter under its old
name with the default :data:`RENAMED`, and a key of its YAML with that value: Hydra refuses a
key that is not in the config before tumbench runs, so the old key must stay there for a user's
``dataset.cache_dir=...`` to reach the code. A value given under the old name is used for the
new one, with a warning that names the key to write instead; both names given is an error.
"""

from __future__ import annotations

#: The default (and YAML value) of a renamed parameter's old name: "not given".
RENAMED = "renamed"


def was_given(value) -> bool:
    """Whether an old name holds a value of its own (anything but :data:`RENAMED`)."""
    return not (isinstance(value, str) and value == RENAMED)


def resolve(owner: str, old: str, old_value, new: str, new_value, new_default, *, key_prefix: str = ""):
    """The value to use for ``new`` and the warning to give (``None`` when the old name was not
    given). Raises ValueError when both names hold a value.

    ``owner`` names the class in the messages; ``key_prefix`` (``"dataset."``) the config group,
    so the message names the key as it is written on the command line.
    """
    if not was_given(old_value):
        return new_value, None
    if new_value != new_default:
        raise ValueError(f"{owner}: {key_prefix}{old} is the old name of {key_prefix}{new}; give only "
                         f"{key_prefix}{new} (got {old}={old_value!r} and {new}={new_value!r})")
    return old_value, (f"{owner}: {key_prefix}{old} is renamed {key_prefix}{new}; using {new}={old_value!r}. "
                       f"Write {key_prefix}{new} instead: the old name will go.")
