"""Keys that were renamed keep working under their old name for a while, and say so.

A renamed constructor parameter (a segmenter's, a dataset's) stays a parameter under its old
name with the default :data:`RENAMED`, and a key of its YAML with that value: Hydra refuses a
key that is not in the config before tumbench runs, so the old key must stay there for a user's
``dataset.cache_dir=...`` to reach the code. A value given under the old name is used for the
new one, with a warning that names the key to write instead; both names given is an error.
"""

from __future__ import annotations

from pipeline.errors import ConfigError

#: The default (and YAML value) of a renamed parameter's old name: "not given".
RENAMED = "renamed"


def was_given(value, former_default=RENAMED) -> bool:
    """Whether an old name holds a value of its own: anything but :data:`RENAMED` and the old
    name's former default (a config of the older kind still lists it, e.g. ``cache_dir: null``)."""
    if isinstance(value, str) and value == RENAMED:
        return False
    return not (former_default is not RENAMED and value == former_default)


def resolve(owner: str, old: str, old_value, new: str, new_value, new_default, *, key_prefix: str = "",
            former_default=RENAMED):
    """The value to use for ``new`` and the warning to give (``None`` when the old name was not
    given). Raises :class:`~pipeline.errors.ConfigError` (a ValueError) keyed by the old name
    when both names hold a value.

    ``owner`` names the class in the messages; ``key_prefix`` (``"dataset."``) the config group,
    so the message names the key as it is written on the command line; ``former_default`` is the
    old name's default before the rename, which means "not given" too.
    """
    if not was_given(old_value, former_default):
        return new_value, None
    if new_value != new_default:
        raise ConfigError(f"{key_prefix}{old}", f"{owner}: {key_prefix}{old} is the old name of {key_prefix}{new}; "
                          f"give only {key_prefix}{new} (got {old}={old_value!r} and {new}={new_value!r})")
    return old_value, (f"{owner}: {key_prefix}{old} is renamed {key_prefix}{new}; using {new}={old_value!r}. "
                       f"Write {key_prefix}{new} instead: the old name will go.")


#: Renamed keys of the datasets: (old, new, the old key's former default).
DATASET_RENAMES = (("cache_dir", "download_dir", None),)
