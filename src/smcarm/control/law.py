"""Control laws compiled outside the package: the kernel contract as a fixed signature,
and the call the compiled loop makes through a law's machine-code address.

A built-in controller's step is one branch of `smcarm.control.dispatch.controller_step`.
A law written elsewhere (a plugin: `smcarm.plugins`) cannot be a branch of that
cached kernel, so it is compiled on its own, with the contract's exact signature
(`LAW_SIGNATURE`), and its address is packed into the controller's parameters
(``cp[LAW_AT]``, `smcarm.control.base`); the dispatch's one plugin branch calls that
address (`call_law`). The simulator, `DiscreteController` and the MuJoCo plant
therefore run a plugin law through the same compiled loop as a built-in, with one
indirect call per step and no recompilation of the loop for a new law.

The address is valid in the process that compiled the law: it is read when the
controller is packed (`law_address`), which happens in the process that runs the
simulation (a sweep's worker builds and packs its own scenarios).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.callconv import excinfo_t
from numba.core.errors import TypingError
from numba.extending import intrinsic

#: A C-contiguous float64 vector: every array of the contract.
VECTOR = types.float64[::1]
#: ``step(cp, t, q, dq, ref, z, dz, u, w)``: see `smcarm.control.base`.
LAW_ARGUMENTS = (VECTOR, types.float64, VECTOR, VECTOR, VECTOR, VECTOR, VECTOR, VECTOR,
                 VECTOR)
LAW_SIGNATURE = types.void(*LAW_ARGUMENTS)
ARGUMENT_NAMES = ("cp", "t", "q", "dq", "ref", "z", "dz", "u", "w")


class LawError(ValueError):
    """A law that cannot be compiled to the contract; the message is one line."""


@intrinsic
def call_law(typingctx, address, cp, t, q, dq, ref, z, dz, u, w):
    """Call the compiled law at ``address`` (int64) with the contract's arguments."""
    given = (cp, t, q, dq, ref, z, dz, u, w)
    for name, have, want in zip(ARGUMENT_NAMES, given, LAW_ARGUMENTS):
        if isinstance(want, types.Array):
            if not (isinstance(have, types.Array) and have.ndim == 1
                    and have.dtype == types.float64 and have.layout == "C"):
                raise TypingError(f"call_law: {name} must be a C-contiguous float64 vector, "
                                  f"got {have}")
        elif have != want:
            raise TypingError(f"call_law: {name} must be float64, got {have}")
    if address != types.int64:
        raise TypingError(f"call_law: address must be int64, got {address}")
    signature = types.void(types.int64, *given)

    def codegen(context, builder, sig, args):
        conv = context.call_conv
        fnty = conv.get_function_type(types.void, LAW_ARGUMENTS)
        callee = builder.inttoptr(args[0], fnty.as_pointer())
        # numba's calling convention (as `BaseCallConv.call_function`): a return slot,
        # an exception-info slot, then the arguments unpacked by their data model
        retty = conv.get_return_type(types.void).pointee
        ret = cgutils.alloca_once(builder, retty)
        builder.store(cgutils.get_null_value(retty), ret)
        exc = cgutils.alloca_once(builder, ir.PointerType(excinfo_t), name="excinfo")
        packed = conv._get_arg_packer(LAW_ARGUMENTS).as_arguments(builder, list(args[1:]))
        builder.call(callee, [ret, exc, *packed])
        return context.get_dummy_value()

    return signature, codegen


def compile_law(fn, where: str):
    """``fn`` compiled to the contract (`LAW_SIGNATURE`) with the package's kernel
    options (cached on disk, no reference counting); `LawError` naming ``where`` and
    numba's first line of complaint if it does not compile."""
    from numba import njit

    from smcarm._jit import OPTIONS

    if getattr(fn, "signatures", None) is not None and hasattr(fn, "py_func"):
        fn = fn.py_func  # an already decorated kernel: compile its Python source again
    try:
        return njit(LAW_SIGNATURE, **OPTIONS)(fn)
    except Exception as exc:  # numba's errors are many lines: keep the first useful one
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        detail = next((line for line in lines if not line.startswith(("-", "During:"))), "")
        raise LawError(f"{where}: the step does not compile to step(cp, t, q, dq, ref, z, dz, "
                       f"u, w) ({type(exc).__name__}: {detail[:200]})") from None


def law_address(compiled) -> int:
    """The machine-code address of a law compiled by `compile_law`, in this process."""
    result = compiled.overloads[LAW_SIGNATURE.args]
    return int(result.library.get_pointer_to_function(result.fndesc.llvm_func_name))
