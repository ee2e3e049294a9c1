#!/usr/bin/python3
"""Writes an ONNX model (opset 13) from the dump of a TF.js graph model made by tfjs_dump.js.

usage: /usr/bin/python3 tfjs_to_onnx.py DUMP_DIR OUT.onnx [--output-names a,b]
                                        [--extra-outputs tf_a:0,tf_b:0]

The graph input is named "input"; outputs are named by --output-names (in the dump's output
order) or output_K. --extra-outputs adds TF tensors as further outputs (to debug a conversion).

Needs only Debian's python3-onnx and python3-numpy. The dump fixes the input shape, so every
tensor's shape is known: shape-only sub-graphs (weights, Shape/Size chains, Fill, Range) are
folded to constants by the dumper, reshaping ops become Reshape to the known shape, and SAME
paddings become explicit pads. Tensors stay NHWC as in TF; convolutions, pooling and
DepthToSpace are wrapped in transposes to NCHW (ONNX Runtime cancels adjacent pairs).
"""

import argparse
import base64
import json
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 13

DTYPES = {"float32": np.float32, "int32": np.int32, "bool": np.bool_}
TF_TYPES = {"DT_FLOAT": TensorProto.FLOAT, "DT_INT32": TensorProto.INT32,
            "DT_BOOL": TensorProto.BOOL, "DT_INT64": TensorProto.INT64}
ONNX_TYPES = {"float32": TensorProto.FLOAT, "int32": TensorProto.INT32,
              "bool": TensorProto.BOOL}


class ConversionError(Exception):
    pass


def AttrS(node, key, default=None):
    a = node["attr"].get(key)
    if a is None or "s" not in a:
        return default
    return base64.b64decode(a["s"]).decode()


def AttrI(node, key, default=0):
    a = node["attr"].get(key)
    return int(a["i"]) if a is not None and "i" in a else default


def AttrB(node, key, default=False):
    a = node["attr"].get(key)
    return bool(a["b"]) if a is not None and "b" in a else default


def AttrF(node, key, default=0.0):
    a = node["attr"].get(key)
    return float(a["f"]) if a is not None and "f" in a else default


def AttrInts(node, key):
    a = node["attr"].get(key)
    if a is None or "list" not in a:
        return []
    return [int(x) for x in a["list"].get("i", [])]


def AttrStrings(node, key):
    a = node["attr"].get(key)
    if a is None or "list" not in a:
        return []
    return [base64.b64decode(x).decode() for x in a["list"].get("s", [])]


class Converter:
    def __init__(self, dump_dir):
        with open(os.path.join(dump_dir, "graph.json")) as f:
            self.info = json.load(f)
        self.values = np.fromfile(os.path.join(dump_dir, "values.bin"), dtype=np.uint8)
        self.nodes = {n["name"]: n for n in self.info["nodes"]}
        self.onnx_nodes = []
        self.initializers = {}
        self.counter = 0

    # Tensors -----------------------------------------------------------------------------
    def Out(self, tensor):
        name, k = tensor.rsplit(":", 1)
        return self.nodes[name]["outputs"][int(k)]

    def Shape(self, tensor):
        return list(self.Out(tensor)["shape"])

    def DType(self, tensor):
        return self.Out(tensor)["dtype"]

    def IsStatic(self, tensor):
        return self.nodes[tensor.rsplit(":", 1)[0]]["static"]

    def Static(self, tensor):
        out = self.Out(tensor)
        if "offset" not in out:
            raise ConversionError(f"{tensor} is not static")
        raw = self.values[out["offset"]:out["offset"] + out["bytes"]]
        store = np.float32 if out["dtype"] == "float32" else np.int32
        a = np.frombuffer(raw.tobytes(), dtype=store).reshape(out["shape"])
        return a.astype(np.bool_) if out["dtype"] == "bool" else a

    def Const(self, array, hint="const"):
        self.counter += 1
        name = f"{hint}__{self.counter}"
        self.initializers[name] = numpy_helper.from_array(np.ascontiguousarray(array), name)
        return name

    def Ref(self, tensor):
        """The ONNX name of a TF tensor; static tensors become initializers once."""
        if self.IsStatic(tensor):
            if tensor not in self.initializers:
                self.initializers[tensor] = numpy_helper.from_array(
                    np.ascontiguousarray(self.Static(tensor)), tensor)
        return tensor

    def Tmp(self, hint):
        self.counter += 1
        return f"{hint}__t{self.counter}"

    def Emit(self, op, inputs, outputs, **attrs):
        self.onnx_nodes.append(helper.make_node(op, inputs, outputs, **attrs))
        return outputs[0] if len(outputs) == 1 else outputs

    def Reshape(self, x, shape, out=None):
        return self.Emit("Reshape", [x, self.Const(np.array(shape, np.int64), "shape")],
                         [out or self.Tmp("reshape")])

    def ToNchw(self, x):
        return self.Emit("Transpose", [x], [self.Tmp("nchw")], perm=[0, 3, 1, 2])

    def ToNhwc(self, x, out):
        return self.Emit("Transpose", [x], [out], perm=[0, 2, 3, 1])

    # Ops ---------------------------------------------------------------------------------
    def Pads(self, node, x_shape, out_shape, kernel_hw, strides, dilations):
        padding = AttrS(node, "padding", "VALID")
        if padding == "VALID":
            return [0, 0, 0, 0]
        if padding == "EXPLICIT":
            p = AttrInts(node, "explicit_paddings")
            return [p[2], p[4], p[3], p[5]]
        if padding != "SAME":
            raise ConversionError(f"{node['name']}: padding {padding}")
        begin, end = [], []
        for d in range(2):
            total = max((out_shape[1 + d] - 1) * strides[d] + (kernel_hw[d] - 1) * dilations[d]
                        + 1 - x_shape[1 + d], 0)
            begin.append(total // 2)
            end.append(total - total // 2)
        return begin + end

    def Conv(self, node, depthwise, fused):
        name = node["name"]
        x, w = node["inputs"][0], node["inputs"][1]
        out = f"{name}:0"
        if AttrS(node, "data_format", "NHWC") != "NHWC":
            raise ConversionError(f"{name}: only NHWC convolutions")
        filt = self.Static(w).astype(np.float32)
        kh, kw, cin, m = filt.shape
        strides = AttrInts(node, "strides")[1:3] or [1, 1]
        dilations = AttrInts(node, "dilations")[1:3] or [1, 1]
        if depthwise:
            weight = filt.transpose(2, 3, 0, 1).reshape(cin * m, 1, kh, kw)
            group = cin
        else:
            weight = filt.transpose(3, 2, 0, 1)
            group = 1
        pads = self.Pads(node, self.Shape(x), self.Shape(out), [kh, kw], strides, dilations)
        inputs = [self.ToNchw(self.Ref(x)), self.Const(weight, "weight")]
        ops = AttrStrings(node, "fused_ops") if fused else []
        args = node["inputs"][2:]
        if ops and ops[0] == "BiasAdd":
            inputs.append(self.Const(self.Static(args[0]).astype(np.float32).reshape(-1), "bias"))
            ops = ops[1:]
            args = args[1:]
        elif ops:
            raise ConversionError(f"{name}: fused ops {ops}")
        y = self.Emit("Conv", inputs, [self.Tmp("conv")], kernel_shape=[kh, kw],
                      strides=strides, dilations=dilations, pads=pads, group=group)
        y = self.ToNhwc(y, self.Tmp("conv_nhwc") if ops else out)
        if not ops:
            return
        if len(ops) != 1:
            raise ConversionError(f"{name}: fused ops {ops}")
        self.Activation(ops[0], y, out, node, args)

    def Activation(self, op, x, out, node, args=()):
        if op == "Relu":
            self.Emit("Relu", [x], [out])
        elif op == "Relu6":
            self.Emit("Clip", [x, self.Const(np.array(0, np.float32), "zero"),
                               self.Const(np.array(6, np.float32), "six")], [out])
        elif op == "Elu":
            self.Emit("Elu", [x], [out])
        elif op == "Sigmoid":
            self.Emit("Sigmoid", [x], [out])
        elif op == "Tanh":
            self.Emit("Tanh", [x], [out])
        elif op == "LeakyRelu":
            self.Emit("LeakyRelu", [x], [out], alpha=AttrF(node, "leakyrelu_alpha", 0.2))
        elif op == "Prelu":
            self.Emit("PRelu", [x, self.Const(self.Static(args[0]).astype(np.float32), "alpha")],
                      [out])
        else:
            raise ConversionError(f"{node['name']}: activation {op}")

    def Pool(self, node, op):
        name = node["name"]
        x = node["inputs"][0]
        ksize = AttrInts(node, "ksize")[1:3]
        strides = AttrInts(node, "strides")[1:3]
        pads = self.Pads(node, self.Shape(x), self.Shape(f"{name}:0"), ksize, strides, [1, 1])
        attrs = dict(kernel_shape=ksize, strides=strides, pads=pads)
        if op == "AveragePool":
            attrs["count_include_pad"] = 0  # TF averages over the valid pixels only
        y = self.Emit(op, [self.ToNchw(self.Ref(x))], [self.Tmp("pool")], **attrs)
        self.ToNhwc(y, f"{name}:0")

    def StridedSlice(self, node):
        name = node["name"]
        x = node["inputs"][0]
        begin = self.Static(node["inputs"][1]).tolist()
        end = self.Static(node["inputs"][2]).tolist()
        stride = self.Static(node["inputs"][3]).tolist()
        bm, em = AttrI(node, "begin_mask"), AttrI(node, "end_mask")
        nm, sm = AttrI(node, "new_axis_mask"), AttrI(node, "shrink_axis_mask")
        if AttrI(node, "ellipsis_mask"):
            raise ConversionError(f"{name}: ellipsis_mask")
        shape = self.Shape(x)
        starts, ends, axes, steps = [], [], [], []
        dim = 0
        for i in range(len(begin)):
            if nm & (1 << i):
                continue
            n = shape[dim]
            b, e, s = begin[i], end[i], stride[i]
            if sm & (1 << i):
                b = b + n if b < 0 else b
                e, s = b + 1, 1
            else:
                if bm & (1 << i):
                    b = 0 if s > 0 else n - 1
                if em & (1 << i):
                    e = n if s > 0 else -(n + 1)
            if not (b == 0 and e >= n and s == 1):
                starts.append(b)
                ends.append(e)
                axes.append(dim)
                steps.append(s)
            dim += 1
        y = self.Ref(x)
        if axes:
            y = self.Emit("Slice", [y, self.Const(np.array(starts, np.int64), "starts"),
                                    self.Const(np.array(ends, np.int64), "ends"),
                                    self.Const(np.array(axes, np.int64), "axes"),
                                    self.Const(np.array(steps, np.int64), "steps")],
                          [self.Tmp("slice")])
        self.Reshape(y, self.Shape(f"{name}:0"), f"{name}:0")

    def Binary(self, node, op):
        a, b = node["inputs"]
        self.Emit(op, [self.Ref(a), self.Ref(b)], [f"{node['name']}:0"])

    def Node(self, node):
        op, name, ins = node["op"], node["name"], node["inputs"]
        out = f"{name}:0"
        simple = {"AddV2": "Add", "Add": "Add", "Sub": "Sub", "Mul": "Mul", "RealDiv": "Div",
                  "Maximum": "Max", "Minimum": "Min", "Less": "Less", "Greater": "Greater",
                  "GreaterEqual": "GreaterOrEqual", "LessEqual": "LessOrEqual",
                  "Equal": "Equal", "LogicalAnd": "And", "LogicalOr": "Or", "Pow": "Pow"}
        unary = {"Abs": "Abs", "Exp": "Exp", "Sigmoid": "Sigmoid", "Reciprocal": "Reciprocal",
                 "Identity": "Identity", "Relu": "Relu", "Tanh": "Tanh", "Sqrt": "Sqrt",
                 "Rsqrt": None, "Neg": "Neg", "Floor": "Floor", "Log": "Log", "Elu": "Elu"}
        if op in simple:
            self.Binary(node, simple[op])
        elif op == "Rsqrt":
            y = self.Emit("Sqrt", [self.Ref(ins[0])], [self.Tmp("sqrt")])
            self.Emit("Reciprocal", [y], [out])
        elif op in unary:
            self.Emit(unary[op], [self.Ref(ins[0])], [out])
        elif op == "Relu6":
            self.Activation("Relu6", self.Ref(ins[0]), out, node)
        elif op == "LeakyRelu":
            self.Emit("LeakyRelu", [self.Ref(ins[0])], [out], alpha=AttrF(node, "alpha", 0.2))
        elif op == "SquaredDifference":
            d = self.Emit("Sub", [self.Ref(ins[0]), self.Ref(ins[1])], [self.Tmp("diff")])
            self.Emit("Mul", [d, d], [out])
        elif op == "FloorDiv":
            if self.DType(out) == "float32":
                d = self.Emit("Div", [self.Ref(ins[0]), self.Ref(ins[1])], [self.Tmp("div")])
                self.Emit("Floor", [d], [out])
            else:  # exact in float32 for |values| < 2^24
                a = self.Emit("Cast", [self.Ref(ins[0])], [self.Tmp("a")], to=TensorProto.FLOAT)
                b = self.Emit("Cast", [self.Ref(ins[1])], [self.Tmp("b")], to=TensorProto.FLOAT)
                d = self.Emit("Floor", [self.Emit("Div", [a, b], [self.Tmp("div")])],
                              [self.Tmp("floor")])
                self.Emit("Cast", [d], [out], to=ONNX_TYPES[self.DType(out)])
        elif op == "AddN":
            self.Emit("Sum", [self.Ref(i) for i in ins], [out])
        elif op == "Cast":
            self.Emit("Cast", [self.Ref(ins[0])], [out], to=TF_TYPES[node["attr"]["DstT"]["type"]])
        elif op in ("Reshape", "ExpandDims", "Squeeze"):
            self.Reshape(self.Ref(ins[0]), self.Shape(out), out)
        elif op == "StridedSlice":
            self.StridedSlice(node)
        elif op == "ConcatV2":
            axis = int(self.Static(ins[-1]))
            rank = len(self.Shape(out))
            self.Emit("Concat", [self.Ref(i) for i in ins[:-1]], [out], axis=axis % rank)
        elif op == "Pack":
            axis = AttrI(node, "axis") % len(self.Shape(out))
            parts = []
            for i in ins:
                s = self.Shape(i)
                parts.append(self.Reshape(self.Ref(i), s[:axis] + [1] + s[axis:]))
            self.Emit("Concat", parts, [out], axis=axis)
        elif op in ("Unpack", "Split"):
            if op == "Unpack":
                x, axis = ins[0], AttrI(node, "axis")
            else:
                x, axis = ins[1], int(self.Static(ins[0]))
            axis %= len(self.Shape(x))
            n = len(node["outputs"])
            parts = [self.Tmp("part") for _ in range(n)]
            self.Emit("Split", [self.Ref(x)], parts, axis=axis)
            for k, p in enumerate(parts):
                self.Reshape(p, self.Shape(f"{name}:{k}"), f"{name}:{k}")
        elif op == "GatherNd":
            idx = self.Emit("Cast", [self.Ref(ins[1])], [self.Tmp("idx")], to=TensorProto.INT64)
            self.Emit("GatherND", [self.Ref(ins[0]), idx], [out])
        elif op == "GatherV2":
            axis = int(self.Static(ins[2]))
            idx = self.Emit("Cast", [self.Ref(ins[1])], [self.Tmp("idx")], to=TensorProto.INT64)
            self.Emit("Gather", [self.Ref(ins[0]), idx], [out], axis=axis)
        elif op == "TopKV2":
            k = np.array([int(self.Static(ins[1]))], np.int64)
            idx = self.Tmp("topk_idx")
            self.Emit("TopK", [self.Ref(ins[0]), self.Const(k, "k")], [out, idx], axis=-1,
                      largest=1, sorted=1)
            self.Emit("Cast", [idx], [f"{name}:1"], to=TensorProto.INT32)
        elif op in ("ArgMax", "ArgMin"):
            axis = int(self.Static(ins[1]))
            y = self.Emit(op, [self.Ref(ins[0])], [self.Tmp("arg")], axis=axis, keepdims=0)
            self.Emit("Cast", [y], [out], to=ONNX_TYPES[self.DType(out)])
        elif op in ("Max", "Min", "Mean", "Sum", "Prod"):
            axes = np.atleast_1d(self.Static(ins[1])).astype(np.int64)
            keep = 1 if AttrB(node, "keep_dims") else 0
            onnx_op = {"Max": "ReduceMax", "Min": "ReduceMin", "Mean": "ReduceMean",
                       "Sum": "ReduceSum", "Prod": "ReduceProd"}[op]
            if onnx_op == "ReduceSum":  # opset 13: axes is an input
                self.Emit(onnx_op, [self.Ref(ins[0]), self.Const(axes, "axes")], [out],
                          keepdims=keep)
            else:
                self.Emit(onnx_op, [self.Ref(ins[0])], [out], axes=axes.tolist(), keepdims=keep)
        elif op in ("Select", "SelectV2"):
            c, a, b = ins
            cond = self.Ref(c)
            cs, os_ = self.Shape(c), self.Shape(out)
            if op == "Select" and len(cs) == 1 and len(os_) > 1:  # TF v1: cond picks rows
                cond = self.Reshape(cond, cs + [1] * (len(os_) - 1))
            self.Emit("Where", [cond, self.Ref(a), self.Ref(b)], [out])
        elif op == "Tile":
            reps = self.Static(ins[1]).astype(np.int64)
            self.Emit("Tile", [self.Ref(ins[0]), self.Const(reps, "repeats")], [out])
        elif op in ("_FusedConv2D", "Conv2D"):
            self.Conv(node, depthwise=False, fused=op.startswith("_"))
        elif op in ("FusedDepthwiseConv2dNative", "DepthwiseConv2dNative"):
            self.Conv(node, depthwise=True, fused=op.startswith("Fused"))
        elif op == "Conv2DBackpropInput":
            self.ConvTranspose(node)
        elif op == "MaxPool":
            self.Pool(node, "MaxPool")
        elif op == "AvgPool":
            self.Pool(node, "AveragePool")
        elif op in ("ResizeBilinear", "ResizeNearestNeighbor"):
            x = ins[0]
            if AttrB(node, "align_corners"):
                mode = "align_corners"
            elif AttrB(node, "half_pixel_centers"):
                mode = "half_pixel" if op == "ResizeBilinear" else "tf_half_pixel_for_nn"
            else:
                mode = "asymmetric"
            extra = {}
            if op == "ResizeNearestNeighbor":
                extra["nearest_mode"] = "round_prefer_ceil" if mode == "align_corners" \
                    else "floor"
            os_ = self.Shape(out)
            sizes = np.array([os_[0], os_[3], os_[1], os_[2]], np.int64)
            y = self.Emit("Resize", [self.ToNchw(self.Ref(x)), "", "",
                                     self.Const(sizes, "sizes")], [self.Tmp("resize")],
                          mode="linear" if op == "ResizeBilinear" else "nearest",
                          coordinate_transformation_mode=mode, **extra)
            self.ToNhwc(y, out)
        elif op in ("Pad", "PadV2", "MirrorPad"):
            p = self.Static(ins[1]).astype(np.int64)
            pads = self.Const(np.concatenate([p[:, 0], p[:, 1]]), "pads")
            inputs = [self.Ref(ins[0]), pads]
            mode = "constant"
            if op == "PadV2":
                inputs.append(self.Ref(ins[2]))
            if op == "MirrorPad":
                mode = "reflect" if AttrS(node, "mode") == "REFLECT" else None
                if mode is None:
                    raise ConversionError(f"{name}: MirrorPad SYMMETRIC")
            self.Emit("Pad", inputs, [out], mode=mode)
        elif op == "DepthToSpace":
            if AttrS(node, "data_format", "NHWC") != "NHWC":
                raise ConversionError(f"{name}: DepthToSpace data_format")
            y = self.Emit("DepthToSpace", [self.ToNchw(self.Ref(ins[0]))], [self.Tmp("d2s")],
                          blocksize=AttrI(node, "block_size"), mode="DCR")
            self.ToNhwc(y, out)
        else:
            raise ConversionError(f"{name}: TF op {op} is not supported")

    def ConvTranspose(self, node):
        name = node["name"]
        _, w, x = node["inputs"]
        out = f"{name}:0"
        filt = self.Static(w).astype(np.float32)  # [kh, kw, out_c, in_c]
        kh, kw = filt.shape[:2]
        strides = AttrInts(node, "strides")[1:3]
        xs, os_ = self.Shape(x), self.Shape(out)
        # The forward convolution maps out -> x; its SAME/VALID pads are the transpose's pads.
        pads = self.Pads(node, os_, xs, [kh, kw], strides, [1, 1])
        out_pad = []
        for d in range(2):
            full = (xs[1 + d] - 1) * strides[d] + kh if d == 0 else \
                (xs[1 + d] - 1) * strides[d] + kw
            out_pad.append(os_[1 + d] - (full - pads[d] - pads[2 + d]))
        y = self.Emit("ConvTranspose", [self.ToNchw(self.Ref(x)),
                                        self.Const(filt.transpose(3, 2, 0, 1), "weight")],
                      [self.Tmp("deconv")], kernel_shape=[kh, kw], strides=strides, pads=pads,
                      output_padding=out_pad)
        self.ToNhwc(y, out)

    # Graph -------------------------------------------------------------------------------
    def Build(self, output_names=(), extra_outputs=()):
        inp = self.info["input"]
        for node in self.info["nodes"]:
            if node["static"] or node["op"] == "Placeholder":
                continue
            self.Node(node)
        outputs = []
        if output_names and len(output_names) != len(self.info["outputs"]):
            raise ConversionError(f"{len(output_names)} output names for "
                                  f"{len(self.info['outputs'])} outputs")
        for k, o in enumerate(self.info["outputs"]):
            name = output_names[k] if output_names else f"output_{k}"
            self.Emit("Identity", [self.Ref(o["name"])], [name])
            outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, o["shape"]))
        for t in extra_outputs:
            name = f"extra_{len(outputs)}"
            self.Emit("Cast", [self.Ref(t)], [name], to=TensorProto.FLOAT)
            outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, self.Shape(t)))
        inputs = [helper.make_tensor_value_info("input", ONNX_TYPES[inp["dtype"]], inp["shape"])]
        # The TF input tensor is fed by the ONNX graph input named "input".
        self.onnx_nodes.insert(0, helper.make_node("Identity", ["input"], [inp["name"]]))
        used = {i for n in self.onnx_nodes for i in n.input}
        inits = [t for k, t in self.initializers.items() if k in used]
        graph = helper.make_graph(self.onnx_nodes, "hybridmap_converted", inputs, outputs,
                                  initializer=inits)
        model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                                  producer_name="hybridmap tools/models/tfjs_to_onnx.py")
        model.doc_string = "converted from " + os.path.basename(self.info["model"])
        onnx.checker.check_model(model)
        return model


def main(argv):
    parser = argparse.ArgumentParser(description="TF.js graph dump (tfjs_dump.js) to ONNX")
    parser.add_argument("dump_dir")
    parser.add_argument("out")
    parser.add_argument("--output-names", default="",
                        help="comma-separated names of the graph outputs (default output_K)")
    parser.add_argument("--extra-outputs", default="",
                        help="comma-separated TF tensors to add as outputs (debugging)")
    args = parser.parse_args(argv[1:])
    names = args.output_names.split(",") if args.output_names else []
    extra = args.extra_outputs.split(",") if args.extra_outputs else []
    try:
        model = Converter(args.dump_dir).Build(names, extra)
    except ConversionError as e:
        sys.stderr.write(f"tfjs_to_onnx: {e}\n")
        return 1
    tmp = args.out + ".tmp"
    onnx.save(model, tmp)
    os.replace(tmp, args.out)
    print(f"tfjs_to_onnx: {len(model.graph.node)} ONNX nodes -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
