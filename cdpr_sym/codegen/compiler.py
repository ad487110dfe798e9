"""Compatibility: the compiler moved to :mod:`cdpr_sym.ccache.compiler`."""

from cdpr_sym.ccache.compiler import *  # noqa: F403
from cdpr_sym.ccache.compiler import __all__  # noqa: F401
