"""Controller types and their registry.

:mod:`.registry` is the registry (it knows no controller); every other module or package here
defines one controller type and registers it when imported: ``none``, ``ankle``, ``nmpc``
(Table I presets, the NMPC builder, :class:`~dcmpc.controllers.nmpc.solver.NMPC`), ``baseline``
(Jeong et al. 2019). Importing this package imports them all, so a new controller type is one
new module here.
"""
import importlib as _importlib
import pkgutil as _pkgutil

from .registry import (BuildContext, ControllerType, build, controller_types, get, limited_parameters,
                       limited_types, parse_table, register, summary_fields, to_plain, type_field, type_name_of,
                       underlay, unregister)

for _module in _pkgutil.iter_modules(__path__):
    if _module.name != "registry":
        _importlib.import_module(f"{__name__}.{_module.name}")

__all__ = ["BuildContext", "ControllerType", "build", "controller_types", "get", "limited_parameters",
           "limited_types", "parse_table", "register", "summary_fields", "to_plain", "type_field", "type_name_of",
           "underlay", "unregister"]
