"""Job kinds, one module each; importing this package imports every module in it, and each
registers its kind (a new kind is a new module here, nothing else to edit)."""

import importlib
import pkgutil

for _module in pkgutil.iter_modules(__path__):
    if not _module.name.startswith("_"):
        importlib.import_module(f"{__name__}.{_module.name}")
