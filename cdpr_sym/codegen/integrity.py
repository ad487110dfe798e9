"""Compatibility: the integrity checks moved to :mod:`cdpr_sym.ccache.integrity`."""

from cdpr_sym.ccache.integrity import *  # noqa: F403
from cdpr_sym.ccache.integrity import __all__  # noqa: F401
