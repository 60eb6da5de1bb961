"""Point the ROS 2 wheels' CMake include paths at this interpreter (run by ./setup.sh).

The wheels' exported CMake targets (``share/<pkg>/cmake/*.cmake``) name the include directories
of the machine they were built on (``/opt/python/cp3XX-cp3XX/include/python3.XX`` and that
prefix's numpy include directory). CMake refuses to generate while those paths do not exist, so
they are rewritten to this interpreter's. Idempotent: rewritten files no longer match.

Usage: python scripts/fix_wheel_cmake.py PREFIX   (the venv the wheels are installed in)
"""

import glob
import os
import re
import sys
import sysconfig

import numpy


def fix(prefix):
    """Rewrite the build machine's include paths under ``prefix``; returns a one-line summary."""
    py_inc = sysconfig.get_paths()['include']
    np_inc = numpy.get_include()
    if not os.path.isfile(os.path.join(py_inc, 'Python.h')):
        raise SystemExit(f'[setup] ERROR: {py_inc}/Python.h missing: install the Python development headers '
                         f'(e.g. apt-get install python3-dev) or use another interpreter (PYTHON=...)')
    rules = [
        # numpy first: its build path also starts with /opt/python/cp3XX-cp3XX/
        (re.compile(r'/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/(?:_core/|core/)?include'),
         np_inc),
        (re.compile(r'/opt/python/cp3\d+-cp3\d+/include/python3\.\d+'), py_inc),
    ]
    changed, seen = 0, set()
    for path in sorted(glob.glob(os.path.join(prefix, 'share', '*', 'cmake', '*.cmake'))):
        with open(path, encoding='utf-8') as stream:
            text = stream.read()
        new = text
        for pattern, replacement in rules:
            seen.update(pattern.findall(new))
            new = pattern.sub(lambda _, r=replacement: r, new)
        if new != text:
            with open(path, 'w', encoding='utf-8') as stream:
                stream.write(new)
            changed += 1
    if not changed:
        return '[setup] CMake include fix: nothing to rewrite (already done)'
    return (f'[setup] CMake include fix: rewrote {changed} files: ' + ', '.join(sorted(seen))
            + f' -> {py_inc}, {np_inc}')


if __name__ == '__main__':
    print(fix(sys.argv[1]))
