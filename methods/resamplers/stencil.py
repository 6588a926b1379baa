"""Tensor-product stencil sums with one vector load per stencil row.

A resampler's inner sum (LaMar, Hamann & Joy 1999, Section 4) over the n x n x n stencil of an
S cell is ``sum_{p,q,r < n} wz[p] wy[q] wx[r] f[o + p*sz + q*sy + r]``: trilinear has n = 2,
Catmull-Rom n = 4. The n samples of a stencil row (fixed p, q) are contiguous in S's C-ordered
memory, so one vector load fetches them. numba does not find this vectorisation by itself
(it emits n^3 scalar loads and a serial chain of multiply-adds, latency-bound at about 25 ns per
Catmull-Rom voxel here), so :func:`tensor_stencil` writes the LLVM IR directly:

* n^2 loads of ``<n x dtype>``, converted to ``<n x double>``;
* per plane p, ``acc_p = sum_q wy[q] * row_{p,q}`` (vector fused multiply-adds; the planes are
  independent chains);
* ``s = (wz[0] acc_0 + wz[1] acc_1) + (wz[2] acc_2 + wz[3] acc_3)`` and the result
  ``sum_r wx[r] s[r]``.

All arithmetic is float64 whatever S's dtype. The caller guarantees that every index lies in
the array (no bounds or negative-index checks are made).
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

_I32 = ir.IntType(32)
_I64 = ir.IntType(64)


def _as_double(builder, v, dtype, vec):
    if isinstance(dtype, types.Float):
        return v if dtype.bitwidth == 64 else builder.fpext(v, vec)
    return builder.sitofp(v, vec) if dtype.signed else builder.uitofp(v, vec)


def _broadcast(builder, x, vec):
    one = builder.insert_element(ir.Constant(vec, ir.Undefined), x, ir.Constant(_I32, 0))
    zeros = ir.Constant(ir.VectorType(_I32, vec.count), [0] * vec.count)
    return builder.shuffle_vector(one, ir.Constant(vec, ir.Undefined), zeros)


def _pairwise(builder, terms):
    while len(terms) > 1:
        terms = [builder.fadd(terms[m], terms[m + 1]) if m + 1 < len(terms) else terms[m]
                 for m in range(0, len(terms), 2)]
    return terms[0]


@intrinsic
def tensor_stencil(typingctx, flat, o, sy, sz, wz, wy, wx):
    """``sum_{p,q,r<n} wz[p] wy[q] wx[r] flat[o + p*sz + q*sy + r]`` as a float64.

    ``flat``: a 1-D contiguous integer or float array (S raveled); ``o``, ``sy``, ``sz``:
    integers (first sample, row and plane strides in elements); ``wz``, ``wy``, ``wx``: tuples
    of n float64 weights, n = 2 or 4.
    """
    if not (isinstance(flat, types.Array) and flat.ndim == 1 and flat.layout == "C"
            and isinstance(flat.dtype, (types.Integer, types.Float))):
        return None
    ws = (wz, wy, wx)
    if not all(isinstance(w, types.UniTuple) and w.dtype == types.float64 for w in ws):
        return None
    n = wz.count
    if n not in (2, 4) or wy.count != n or wx.count != n:
        return None
    sig = types.float64(flat, o, sy, sz, wz, wy, wx)

    def codegen(context, builder, signature, args):
        aty = signature.args[0]
        data = cgutils.create_struct_proxy(aty)(context, builder, value=args[0]).data
        raw_vec = ir.VectorType(context.get_data_type(aty.dtype), n)
        vec = ir.VectorType(ir.DoubleType(), n)
        fma_fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(vec, [vec, vec, vec]), f"llvm.fma.v{n}f64")
        o_, sy_, sz_ = (context.cast(builder, args[m], signature.args[m], types.int64)
                        for m in (1, 2, 3))
        wzs, wys, wxs = (cgutils.unpack_tuple(builder, args[m], n) for m in (4, 5, 6))
        weighted_planes = []
        for p in range(n):
            plane = builder.add(o_, builder.mul(sz_, ir.Constant(_I64, p)))
            acc = None
            for q in range(n):
                idx = builder.add(plane, builder.mul(sy_, ir.Constant(_I64, q)))
                ptr = builder.bitcast(builder.gep(data, [idx], inbounds=True),
                                      raw_vec.as_pointer())
                row = _as_double(builder, builder.load(ptr, align=aty.dtype.bitwidth // 8),
                                 aty.dtype, vec)
                w = _broadcast(builder, wys[q], vec)
                acc = builder.fmul(w, row) if acc is None else builder.call(fma_fn, [w, row, acc])
            weighted_planes.append(builder.fmul(_broadcast(builder, wzs[p], vec), acc))
        s = _pairwise(builder, weighted_planes)
        wxv = ir.Constant(vec, ir.Undefined)
        for r in range(n):
            wxv = builder.insert_element(wxv, wxs[r], ir.Constant(_I32, r))
        m = builder.fmul(s, wxv)
        return _pairwise(builder, [builder.extract_element(m, ir.Constant(_I32, r))
                                   for r in range(n)])

    return sig, codegen
