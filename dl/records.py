"""Record classes written by hand: what ``@dataclass`` gave the kernel's, parser's, tactics'
and pipeline's records, without importing ``dataclasses`` at start-up.

``import dataclasses`` costs about 12 ms (it pulls in ``inspect``, ``ast``, ``dis`` and
``tokenize``) and every ``@dataclass`` about a millisecond more (it writes and compiles the
methods' source): paid on every ``dl`` start, for a one-question run more than its proof.
Here each class writes its own ``__init__`` (with what its ``__post_init__`` did), declares its
fields as annotations, and :func:`record` adds the rest from the field list, as the frozen
syntax nodes of ``dl.syntax`` do:

* ``__eq__``: same class and equal compared fields (as a tuple, like a dataclass's); a mutable
  record is unhashable (``__hash__ = None``), a frozen one hashes its compared fields;
* ``__repr__`` ``Name(field=value, ...)`` over the shown fields (unless the class has one);
* frozen: assignment and deletion raise ``dataclasses.FrozenInstanceError``;
* slotted and frozen: ``__getstate__``/``__setstate__`` carry every field, as a slotted frozen
  dataclass's do (pickling for ``--jobs``, ``copy``);
* ``__match_args__`` (the ``__init__`` parameters) and ``__dataclass_fields__`` /
  ``__dataclass_params__``, made on first use from a shadow dataclass, so that
  ``dataclasses.fields``, ``replace``, ``asdict`` and ``is_dataclass`` see what they saw.

``tests/test_records.py`` checks every converted class against its field list
written out there.  This module imports nothing of ``dl``: every layer may use it.
"""
from __future__ import annotations

from operator import attrgetter

__all__ = ["record"]


def _getter(names: tuple[str, ...]):
    """``obj -> tuple of the fields names`` (always a tuple, as a dataclass compares)."""
    if len(names) > 1:
        return attrgetter(*names)
    if names:
        one = names[0]
        return lambda obj: (getattr(obj, one),)
    return lambda obj: ()


class _DataclassView:
    """``__dataclass_fields__`` / ``__dataclass_params__`` of a record class, made on first use
    (``import dataclasses`` and one shadow class whose methods are not generated), then kept
    on the class itself."""

    def __init__(self, attribute: str):
        self.attribute = attribute

    def __get__(self, obj, cls):
        spec = cls.__dict__.get("_record")
        if spec is None:                          # a subclass that is not a record itself
            raise AttributeError(self.attribute)
        import dataclasses
        init = cls.__init__.__code__
        params = init.co_varnames[1:init.co_argcount + init.co_kwonlyargcount]
        defaults = dict(zip(reversed(init.co_varnames[1:init.co_argcount]),
                            reversed(cls.__init__.__defaults__ or ())))
        defaults.update(cls.__init__.__kwdefaults__ or {})
        fields = []
        for name in spec["fields"]:
            options = {"compare": name in spec["compared"], "repr": name in spec["shown"],
                       "init": name in params}
            if name in defaults:
                options["default"] = defaults[name]
            elif name not in params:
                options["default"] = None
            fields.append((name, spec["annotations"][name], dataclasses.field(**options)))
        shadow = dataclasses.make_dataclass(
            cls.__name__, fields, init=False, repr=False, eq=False, match_args=False,
            namespace={"__doc__": cls.__doc__ or cls.__name__})
        params_of = dataclasses.make_dataclass(
            "_Params", [], init=True, repr=True, eq=spec["eq"], frozen=spec["frozen"])
        type.__setattr__(cls, "__dataclass_fields__", shadow.__dataclass_fields__)
        type.__setattr__(cls, "__dataclass_params__", params_of.__dataclass_params__)
        return cls.__dict__[self.attribute]


def _frozen_error(message: str) -> Exception:
    from dataclasses import FrozenInstanceError
    return FrozenInstanceError(message)


def record(cls=None, *, frozen: bool = False, uncompared: tuple[str, ...] = (),
           hidden: tuple[str, ...] = ()):
    """Declare a record class: its fields are its annotations, in order; ``uncompared`` fields
    take no part in equality or hashing, ``hidden`` ones are left out of ``repr``.  The class
    writes its own ``__init__``; a frozen one fills its fields with ``object.__setattr__``."""
    def declare(cls):
        annotations = dict(cls.__dict__.get("__annotations__", {}))
        fields = tuple(annotations)
        for name in (*uncompared, *hidden):
            if name not in annotations:
                raise TypeError(f"{cls.__name__}: {name!r} is not a field")
        if "__init__" not in cls.__dict__:
            raise TypeError(f"{cls.__name__}: a record writes its own __init__")
        compared = tuple(f for f in fields if f not in uncompared)
        shown = tuple(f for f in fields if f not in hidden)
        cls._record = {"fields": fields, "compared": compared, "shown": shown,
                       "annotations": annotations, "frozen": frozen, "eq": True}
        cls._fields = fields
        init = cls.__init__.__code__
        cls.__match_args__ = tuple(n for n in init.co_varnames[1:init.co_argcount] if n in fields)
        key = _getter(compared)

        def __eq__(self, other):
            if other.__class__ is self.__class__:
                return key(self) == key(other)
            return NotImplemented
        cls.__eq__ = __eq__
        if "__hash__" not in cls.__dict__ or cls.__dict__["__hash__"] is None:
            if frozen:
                def __hash__(self):
                    return hash(key(self))
                cls.__hash__ = __hash__
            else:
                cls.__hash__ = None           # mutable and compared: unhashable, as a dataclass

        if "__repr__" not in cls.__dict__:
            def __repr__(self):
                inner = ", ".join(f"{n}={getattr(self, n)!r}" for n in shown)
                return f"{self.__class__.__qualname__}({inner})"
            cls.__repr__ = __repr__

        if frozen:
            def __setattr__(self, name, value):
                if type(self) is cls or name in fields:
                    raise _frozen_error(f"cannot assign to field {name!r}")
                object.__setattr__(self, name, value)

            def __delattr__(self, name):
                if type(self) is cls or name in fields:
                    raise _frozen_error(f"cannot delete field {name!r}")
                object.__delattr__(self, name)
            cls.__setattr__, cls.__delattr__ = __setattr__, __delattr__
            if "__slots__" in cls.__dict__:
                every = attrgetter(*fields) if len(fields) > 1 else _getter(fields)

                def __getstate__(self):
                    return list(every(self))

                def __setstate__(self, state):
                    for name, value in zip(fields, state):
                        object.__setattr__(self, name, value)
                cls.__getstate__, cls.__setstate__ = __getstate__, __setstate__
        for attribute in ("__dataclass_fields__", "__dataclass_params__"):
            type.__setattr__(cls, attribute, _DataclassView(attribute))
        for f in (cls.__eq__, cls.__repr__, getattr(cls, "__hash__", None),
                  cls.__setattr__, cls.__delattr__):
            if f is not None and getattr(f, "__qualname__", "").startswith("record."):
                f.__qualname__ = f"{cls.__qualname__}.{f.__name__}"
        return cls
    return declare if cls is None else declare(cls)
