"""The runtime layer: how and where the library's programs run, and how they are measured.

Below every other layer (it imports only `hexjax.errors`): a batch axis laid out over the
devices and processes (`sharding`, SPEC §8); the CPU runtime settings (`xla_cpu`) and the JAX
platform asked for, its memory taken on demand (`platforms`), both process-wide and set by the
command line before the first computation; JAX's persistent compilation cache per machine type
(`compilation_cache`) and compiled programs kept as executables (`program_cache`); timing of
compiled programs, the kernels they launch (`hlo_kernels`) and the device's measured peaks
(`measure`); a lanes-last step unrolled over its component axes (`component_unroll`) and
a lanes-last scan as one Pallas kernel on it (`lane_scan`); a count or an estimated memory
checked against its limit (`limits`); frozen dataclasses as pytrees rebuilt without their
``__init__`` (`pytree`).
"""

from hexjax.runtime.compilation_cache import cache_compilations as cache_compilations
from hexjax.runtime.limits import check_count as check_count
from hexjax.runtime.limits import check_memory as check_memory
from hexjax.runtime.program_cache import ProgramCache as ProgramCache
