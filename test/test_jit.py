"""amb_ros.jit: one source for the Python stations and the compiled loop, and numba's
disk cache stamped with every file a compiled function reaches."""
import os
import subprocess
import sys

from amb_ros import jit
from amb_ros.analysis import cascade
from amb_ros.engine import layout, loop_kernel
from amb_ros.model import integrate, kernels, magnet, modal, rigid, touchdown


def _files(*mods):
    return {os.path.abspath(m.__file__) for m in mods}


def test_a_compiled_function_reaches_the_files_of_the_functions_it_calls():
    """rigid_rk4 -> rigid.rigid_derivative -> magnet.pair_from_flux, and the RK4 of
    integrate; flexible_rk4 -> modal.modal_derivative; loop_block reaches the cascade's
    update, the projections and the force law through the stations' steps."""
    assert set(jit.sources(kernels.rigid_rk4.py_func)) == _files(kernels, rigid, magnet,
                                                                 integrate)
    assert set(jit.sources(kernels.flexible_rk4.py_func)) == _files(kernels, modal, rigid,
                                                                    magnet, integrate)
    got = set(jit.sources(loop_kernel.loop_block.py_func))
    # numba freezes imported constants into the machine code: their files count too
    assert _files(layout) <= got, got
    assert _files(loop_kernel, kernels, rigid, magnet, touchdown, cascade) <= got, got


def test_the_cache_stamps_an_entry_with_the_hash_of_all_those_files(tmp_path):
    """An edit of the force law alone (another file than the kernel's) changes the
    stamp numba checks before it loads a kernel, so the kernel compiles anew."""
    loc = kernels.rigid_rk4._cache._impl.locator
    assert type(loc).__name__.startswith('OneSource')
    files = jit.sources(kernels.rigid_rk4.py_func)
    before = loc.get_source_stamp()
    assert before == jit._stamp(files)
    copy = [str(tmp_path / os.path.basename(f)) for f in files]
    for src, dst in zip(files, copy):
        with open(src) as a, open(dst, 'w') as b:
            b.write(a.read())
    assert jit._stamp(copy) != before          # the paths are part of the stamp
    same = jit._stamp(copy)
    with open(copy[files.index(os.path.abspath(magnet.__file__))], 'a') as f:
        f.write('\n# an edit\n')
    assert jit._stamp(copy) != same


def test_marking_a_function_does_not_import_numba():
    """A Python-only run (the model, the laws) never loads numba; the kernels do."""
    code = ('import sys; import amb_ros.control.cascade_axis, amb_ros.model.plant; '
            'print("numba" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == 'False'


def test_a_marked_function_is_the_same_object_in_python():
    assert cascade.cascade_update.__module__ == 'amb_ros.analysis.cascade'
    assert not hasattr(cascade.cascade_update, 'py_func')     # not a dispatcher
