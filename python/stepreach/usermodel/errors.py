"""The errors of user model definitions and their builds."""

from ..errors import InvalidArgument, StepreachError


class DefinitionError(InvalidArgument):
    """A model definition is wrong: the message names the field and what is wrong."""


class BuildError(StepreachError, RuntimeError):
    """The generated C code of a model did not compile (the message has the compiler's
    output and the path of the generated file), or there is no C compiler."""
