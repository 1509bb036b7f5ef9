"""Fill any ROS message with non-default values, field by field, for round-trip tests."""

import array
import importlib
import itertools

import numpy as np

_counter = itertools.count(1)

_SCALARS = {
    'boolean': lambda n: True,
    'octet': lambda n: bytes([n % 256 or 1]),
    'char': lambda n: n % 127 or 1,
    'float': lambda n: float(n) + 0.5,
    'double': lambda n: float(n) + 0.25,
    'int8': lambda n: n % 127 or 1,
    'uint8': lambda n: n % 255 or 1,
    'int16': lambda n: n,
    'uint16': lambda n: n,
    'int32': lambda n: -n,
    'uint32': lambda n: n,
    'int64': lambda n: -n,
    'uint64': lambda n: n,
    'string': lambda n: f'value_{n}',
    'wstring': lambda n: f'wide_{n}',
}


def _message_class(type_name: str):
    package, *middle, name = type_name.split('/')
    module = importlib.import_module(f'{package}.{middle[0] if middle else "msg"}')
    return getattr(module, name)


def _value(type_name: str):
    n = next(_counter)
    if type_name in _SCALARS:
        return _SCALARS[type_name](n)
    if type_name.startswith('string<'):
        return f'v{n}'
    return filled(_message_class(type_name)())


def _field_value(field_type: str):
    if field_type.startswith('sequence<'):
        inner = field_type[len('sequence<') : -1].split(',')[0]
        values = [_value(inner) for _ in range(3)]
    elif '[' in field_type and field_type.endswith(']'):
        inner, size = field_type[:-1].split('[')
        values = [_value(inner) for _ in range(int(size))]
    else:
        return _value(field_type)
    return values


def filled(message):
    """Set every field of message to a non-default value (recursively)."""
    for name, field_type in message.get_fields_and_field_types().items():
        setattr(message, name, _field_value(field_type))
    return message


def differences(a, b, prefix=''):
    """Field paths where two messages of the same type differ (empty list = equal)."""
    found = []
    for name in a.get_fields_and_field_types():
        va, vb = getattr(a, name), getattr(b, name)
        path = f'{prefix}{name}'
        if hasattr(va, 'get_fields_and_field_types'):
            found += differences(va, vb, path + '.')
        elif isinstance(va, (list, tuple)) and va and hasattr(va[0], 'get_fields_and_field_types'):
            if len(va) != len(vb):
                found.append(path)
            else:
                for i, (xa, xb) in enumerate(zip(va, vb)):
                    found += differences(xa, xb, f'{path}[{i}].')
        elif isinstance(va, (array.array, np.ndarray, list, tuple)):
            if list(va) != list(vb):
                found.append(path)
        elif va != vb:
            found.append(path)
    return found
