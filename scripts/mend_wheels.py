"""Mend the ROS 2 Jazzy PyPI wheels so the venv works as an ament prefix (docs/design.md §2.1).

The wheels' CMake export files name the include directories of the machine that
built them (/opt/python/cp311-cp311/...). rosidl_generate_interfaces then fails
at generate time, so those paths are rewritten to this interpreter's include
directory and numpy's. Running it again changes nothing.
"""

import pathlib
import sys
import sysconfig

import numpy

BUILD_PYTHON_INCLUDE = '/opt/python/cp311-cp311/include/python3.11'
BUILD_NUMPY_INCLUDE = '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include'


def mend(prefix: pathlib.Path) -> int:
    """Rewrite the build machine's paths in every CMake file under prefix/share."""
    replacements = {
        BUILD_NUMPY_INCLUDE: numpy.get_include(),
        BUILD_PYTHON_INCLUDE: sysconfig.get_paths()['include'],
    }
    mended = 0
    for path in (prefix / 'share').rglob('*.cmake'):
        text = path.read_text()
        if '/opt/python/cp311-cp311' not in text:
            continue
        for old, new in replacements.items():
            text = text.replace(old, new)
        path.write_text(text)
        mended += 1
    return mended


if __name__ == '__main__':
    prefix = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)
    print(f'mend_wheels: rewrote build-machine paths in {mend(prefix)} CMake files under {prefix}/share')
