"""Environment classes (imported lazily by the registry's string entry points)."""
