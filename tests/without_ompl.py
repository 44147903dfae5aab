"""A script prelude for subprocess tests: the interpreter behaves as if OMPL were not installed
(any import of `ompl` or `ompl.*` raises ImportError), so a test can show what works without it."""

BLOCK_OMPL = """
import sys

class BlockOmpl:
    '''As if OMPL were not installed.'''
    def find_spec(self, name, path=None, target=None):
        if name == "ompl" or name.startswith("ompl."):
            raise ImportError(f"No module named {name!r} (blocked by the test)")
        return None

sys.meta_path.insert(0, BlockOmpl())
"""
