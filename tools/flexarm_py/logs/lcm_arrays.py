"""Fixed-size LCM messages as numpy arrays, decoded many at a time.

The layout comes from the lcm-gen Python class itself (`__slots__`, `__typenames__`,
`__dimensions__`, nested types by their class): a big-endian numpy structured dtype of the
encoding, the 8-byte type fingerprint first. Concatenated encodings (a channel's payloads) are
then one `np.frombuffer`. A type with a string or a variable-length array has no fixed size
(fixed_dtype raises TypeError); such messages are decoded one by one with the class.
"""

from __future__ import annotations

import functools
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

FINGERPRINT = "_fingerprint"  # the dtype's first field: the type hash every encoding starts with

# LCM primitive types -> numpy (big endian, as LCM encodes them).
_PRIMITIVES = {"int8_t": ">i1", "int16_t": ">i2", "int32_t": ">i4", "int64_t": ">i8", "float": ">f4",
               "double": ">f8", "boolean": ">i1", "byte": ">u1"}


def _nested_class(lcm_class: Any, typename: str) -> Any:
    """The generated class of a nested type ("package.name"), from the module of lcm_class's package."""
    package = sys.modules[lcm_class.__module__.rpartition(".")[0] or lcm_class.__module__]
    return getattr(package, typename.rpartition(".")[2])


def _struct_dtype(lcm_class: Any) -> "np.dtype[Any]":
    import numpy as np

    fields: list[tuple[str, Any, tuple[int, ...]]] = []
    for name, typename, dims in zip(lcm_class.__slots__, lcm_class.__typenames__, lcm_class.__dimensions__):
        shape = tuple(dims or ())
        if not all(isinstance(d, int) for d in shape):
            raise TypeError(f"{lcm_class.__name__}.{name}: variable-length array, no fixed size")
        if typename in _PRIMITIVES:
            base: Any = np.dtype(_PRIMITIVES[typename])
        elif typename == "string":
            raise TypeError(f"{lcm_class.__name__}.{name}: a string, no fixed size")
        else:
            base = _struct_dtype(_nested_class(lcm_class, typename))  # nested: encoded without fingerprint
        fields.append((name, base, shape))
    return np.dtype(fields)


@functools.lru_cache(maxsize=None)
def fixed_dtype(lcm_class: Any) -> "np.dtype[Any]":
    """The structured dtype of lcm_class's encoding (its fingerprint, then its fields); TypeError
    if the type has no fixed size."""
    import numpy as np

    body = _struct_dtype(lcm_class)
    return np.dtype([(FINGERPRINT, ">u8"), *((n, body[n]) for n in body.names or ())])


def decode(lcm_class: Any, payloads: bytes) -> "np.ndarray[Any, Any]":
    """Concatenated encodings of the fixed-size type lcm_class as a read-only record array, one
    record per message. ValueError when the length is no whole number of messages or a message is
    of another type (its fingerprint)."""
    import numpy as np

    dtype = fixed_dtype(lcm_class)
    if len(payloads) % dtype.itemsize:
        raise ValueError(f"{len(payloads)} bytes are no whole number of {lcm_class.__name__} messages "
                         f"({dtype.itemsize} bytes)")
    messages = np.frombuffer(payloads, dtype=dtype)
    if (messages[FINGERPRINT] != int.from_bytes(lcm_class._get_packed_fingerprint(), "big")).any():
        raise ValueError(f"a message that is no {lcm_class.__name__} (its type fingerprint)")
    return messages
