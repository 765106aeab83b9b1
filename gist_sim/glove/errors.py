"""The glove readers' error and warning: one-line messages that name the file and the problem."""

from __future__ import annotations

from gist_sim import validate


class GloveDataError(validate.InputError):
    """A recording that cannot be read; the message names the file, the line and the problem."""


class UnknownFormatError(GloveDataError):
    """A file whose content matches no glove format (`detect_format`): the caller says how to name one."""


class GloveDataWarning(UserWarning):
    """A recording that loads but looks suspicious: repeated frames, saturated or absent sensors."""
