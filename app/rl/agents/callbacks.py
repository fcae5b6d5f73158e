"""Calls from compiled code into Python through C function pointers held as plain integers.

The participant's hooks are reached through ctypes callbacks. Passing ctypes objects into
compiled functions costs on every call, even when no callback is made; an address in an
int64 array costs nothing, so the loops carry addresses and these intrinsics call them.
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

I64 = ir.IntType(64)
F64 = ir.DoubleType()


def _caller(ret: ir.Type, n_args: int) -> Any:
    """Codegen calling the address in the first argument with the remaining int64s."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ret, [I64] * n_args)
        pointer = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(pointer, list(args[1:]))

    return codegen


@intrinsic
def call_i1(typingctx: Any, address: Any, x: Any) -> Any:
    """int64 f(int64) at ``address``."""
    return types.int64(types.int64, types.int64), _caller(I64, 1)


@intrinsic
def call_i2(typingctx: Any, address: Any, x: Any, y: Any) -> Any:
    """int64 f(int64, int64) at ``address``."""
    return types.int64(types.int64, types.int64, types.int64), _caller(I64, 2)


@intrinsic
def call_f3(typingctx: Any, address: Any, x: Any, y: Any, z: Any) -> Any:
    """double f(int64, int64, int64) at ``address``."""
    return types.float64(types.int64, types.int64, types.int64, types.int64), _caller(F64, 3)


@intrinsic
def prefetch_row(typingctx: Any, table: Any, row: Any) -> Any:
    """Ask the CPU to start loading ``table[row]`` (a hint; it changes no value)."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        array = context.make_array(signature.args[0])(context, builder, args[0])
        stride = builder.extract_value(array.strides, 0)
        base = builder.ptrtoint(array.data, I64)
        address = builder.add(base, builder.mul(args[1], stride))
        pointer = builder.inttoptr(address, ir.IntType(8).as_pointer())
        fnty = ir.FunctionType(ir.VoidType(), [pointer.type, ir.IntType(32), ir.IntType(32), ir.IntType(32)])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0i8")
        builder.call(
            fn,
            [
                pointer,
                ir.Constant(ir.IntType(32), 0),
                ir.Constant(ir.IntType(32), 3),
                ir.Constant(ir.IntType(32), 1),
            ],
        )
        return context.get_dummy_value()

    return types.void(table, types.int64), codegen


def _pointer_intrinsic(dtype: Any) -> Any:
    """An intrinsic turning an int64 address into a typed pointer."""

    @intrinsic
    def as_pointer(typingctx: Any, address: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return types.CPointer(dtype)(types.int64), codegen

    return as_pointer


as_int64_pointer = _pointer_intrinsic(types.int64)
as_float64_pointer = _pointer_intrinsic(types.float64)
