"""The package's numba decorator: :func:`numba.njit` without the C-callable (cfunc) wrapper.

numba compiles, for every jitted function, a wrapper that lets it be passed as a first-class function
value to other compiled code. The model never does that (its functions call each other statically),
and the wrappers cost about an eighth of a cold compile (``docs/cache.md``). Everything else is
numba's own ``njit``: the same options, the same machine code for the model.
"""
import numba


def njit(*args, **options):
    """``numba.njit`` with ``no_cfunc_wrapper=True`` (a keyword given here takes precedence)."""
    options.setdefault("no_cfunc_wrapper", True)
    if args and callable(args[0]):
        return numba.njit(**options)(args[0])
    return numba.njit(*args, **options)
