"""Package namespaces that load their modules on first use (PEP 562), so that importing a
package (for example to build the command-line parser) does not import MuJoCo, Dask or
pandas until one of its names is used."""

from __future__ import annotations

import importlib

__all__ = ["lazy_namespace"]


def lazy_namespace(package: str, namespace: dict, exports: dict[str, tuple[str, ...]]) -> list[str]:
    """Install ``__getattr__`` and ``__dir__`` in ``namespace`` (a package's ``globals()``)
    that import ``package.<module>`` when one of ``exports[module]`` is first used;
    returns the package's ``__all__``."""
    where = {name: module for module, names in exports.items() for name in names}
    names = [name for module_names in exports.values() for name in module_names]

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    namespace["__getattr__"] = __getattr__
    namespace["__dir__"] = __dir__
    return names
