#pragma once
// A structural check of an ONNX file before OpenCV DNN parses it, private to the detector.
// OpenCV 4.6's importer trusts every tensor's declared shape and copies that many bytes from
// its data: a tensor whose data is shorter than its dims say reads past the buffer (found by
// fuzz_onnx_model). This walks the protobuf wire format (ModelProto -> GraphProto -> node
// attributes and initializers, subgraphs included) and checks each TensorProto's element count
// against its data, and refuses external data (it would make OpenCV open other files).
#include <string>

namespace pomona::detect::detail {

// Throws pomona::Error naming `path` and the first inconsistency found.
void checkOnnxModel(const std::string& bytes, const std::string& path);

}  // namespace pomona::detect::detail
