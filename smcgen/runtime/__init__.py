"""Runtime stage: build generated C with the system compiler, cache it, load it with ctypes."""
from smcgen.runtime.build import BuiltLibrary, build, build_lock, cached_build
from smcgen.runtime.loader import CompiledController, StaleLibraryError, load

__all__ = ["BuiltLibrary", "build", "build_lock", "cached_build", "CompiledController",
           "StaleLibraryError", "load"]
