"""The names of the radiosonde formats the readers know (see
:mod:`app.soundings.readers`), in a module of their own so the CLI can offer
them as choices without importing the readers (numpy, and numba through the
atmosphere)."""

from typing import Literal, get_args

Format = Literal["uwyo-text-list", "uwyo-text-csv", "igra2", "spc", "csv", "json"]
FORMATS: tuple[str, ...] = get_args(Format)
