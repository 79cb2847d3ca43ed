#include "detect/onnx_model_check.hpp"

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "pomona/error.hpp"

namespace pomona::detect::detail {
namespace {

// Protobuf wire types.
enum Wire { kVarint = 0, kFixed64 = 1, kBytes = 2, kFixed32 = 5 };

// A view of one protobuf message; every read is bounds-checked.
class Message {
 public:
  Message(const std::uint8_t* p, const std::uint8_t* end) : p_(p), end_(end) {}
  bool done() const { return p_ >= end_; }

  // The next field's number and wire type; false at a malformed tag.
  bool next(std::uint64_t* field, int* wire) {
    std::uint64_t tag = 0;
    if (!varint(&tag)) return false;
    *field = tag >> 3;
    *wire = static_cast<int>(tag & 7);
    return *field != 0;
  }
  bool varint(std::uint64_t* v) {
    *v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p_ >= end_) return false;
      const std::uint8_t b = *p_++;
      *v |= std::uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) return true;
    }
    return false;
  }
  // A length-delimited payload as a sub-message.
  bool bytes(Message* sub) {
    std::uint64_t n = 0;
    if (!varint(&n) || n > static_cast<std::uint64_t>(end_ - p_)) return false;
    *sub = Message(p_, p_ + n);
    p_ += n;
    return true;
  }
  size_t size() const { return static_cast<size_t>(end_ - p_); }
  std::string text() const { return std::string(reinterpret_cast<const char*>(p_), size()); }
  bool skip(int wire) {
    std::uint64_t v;
    Message m(nullptr, nullptr);
    switch (wire) {
      case kVarint: return varint(&v);
      case kFixed64: return advance(8);
      case kBytes: return bytes(&m);
      case kFixed32: return advance(4);
      default: return false;  // groups (3, 4) are not used by ONNX
    }
  }

 private:
  bool advance(size_t n) {
    if (n > size()) return false;
    p_ += n;
    return true;
  }
  const std::uint8_t* p_;
  const std::uint8_t* end_;
};

// Bytes per element of an ONNX TensorProto.DataType with a fixed size; 0 for others.
int elementSize(std::uint64_t type) {
  switch (type) {
    case 2:
    case 3:
    case 9: return 1;  // uint8, int8, bool
    case 4:
    case 5:
    case 10:
    case 16: return 2;  // uint16, int16, float16, bfloat16
    case 1:
    case 6:
    case 12: return 4;  // float, int32, uint32
    case 7:
    case 11:
    case 13: return 8;  // int64, double, uint64
    default: return 0;
  }
}

// The TensorProto field ONNX stores a data type's elements in when not in raw_data: 4
// float_data, 5 int32_data, 6 string_data, 7 int64_data, 10 double_data, 11 uint64_data; 0 for
// none (undefined types).
std::uint64_t typedFieldOf(std::uint64_t type) {
  switch (type) {
    case 1:
    case 14: return 4;  // float, complex64
    case 2:
    case 3:
    case 4:
    case 5:
    case 6:
    case 9:
    case 10:
    case 16: return 5;  // uint8, int8, uint16, int16, int32, bool, float16, bfloat16
    case 8: return 6;   // string
    case 7: return 7;   // int64
    case 11:
    case 15: return 10;  // double, complex128
    case 12:
    case 13: return 11;  // uint32, uint64
    default: return 0;
  }
}

class Checker {
 public:
  explicit Checker(const std::string& path) : path_(path) {}

  void model(Message m) {
    forEach(m, "model", [&](std::uint64_t field, int wire, Message& msg) {
      if (field == 7 && wire == kBytes) return sub(msg, [&](Message g) { graph(g, 0, {}); });
      return msg.skip(wire);
    });
  }

 private:
  template <typename F>
  void forEach(Message& m, const char* what, F&& on_field) {
    std::uint64_t field;
    int wire;
    while (!m.done()) {
      if (!m.next(&field, &wire) || !on_field(field, wire, m)) fail(std::string("malformed protobuf in ") + what);
    }
  }
  template <typename F>
  bool sub(Message& m, F&& f) {
    Message s(nullptr, nullptr);
    if (!m.bytes(&s)) return false;
    f(s);
    return true;
  }

  // Every node input must be a graph input, an initializer, an outer-scope name (subgraphs) or
  // an earlier node's output, in order, as ONNX requires: OpenCV dereferenced a missing weight
  // (found by fuzz_onnx_model).
  void graph(Message m, int depth, std::set<std::string> visible) {
    if (depth > 16) fail("subgraphs nested deeper than 16");
    Message first = m;
    forEach(first, "graph", [&](std::uint64_t field, int wire, Message& msg) {
      if (field == 5 && wire == kBytes) return sub(msg, [&](Message t) { visible.insert(tensor(t)); });  // initializer
      if (field == 11 && wire == kBytes) return sub(msg, [&](Message v) { visible.insert(nameOf(v, 1)); });  // input
      return msg.skip(wire);
    });
    std::vector<std::string> outputs;
    forEach(m, "graph", [&](std::uint64_t field, int wire, Message& msg) {
      if (field == 1 && wire == kBytes) return sub(msg, [&](Message n) { node(n, depth, visible); });
      if (field == 12 && wire == kBytes) return sub(msg, [&](Message v) { outputs.push_back(nameOf(v, 1)); });
      return msg.skip(wire);
    });
    for (const auto& o : outputs)
      if (!visible.count(o)) fail("graph output '" + o.substr(0, 40) + "' is produced by no node");
  }

  void node(Message m, int depth, std::set<std::string>& visible) {
    std::vector<std::string> inputs, outputs;
    forEach(m, "node", [&](std::uint64_t field, int wire, Message& msg) {
      if (field == 1 && wire == kBytes) return string(msg, &inputs);
      if (field == 2 && wire == kBytes) return string(msg, &outputs);
      if (field == 5 && wire == kBytes) return sub(msg, [&](Message a) { attribute(a, depth, visible); });
      return msg.skip(wire);
    });
    for (const auto& in : inputs)
      if (!in.empty() && !visible.count(in)) fail("node input '" + in.substr(0, 40) + "' is defined nowhere before it");
    visible.insert(outputs.begin(), outputs.end());
  }

  void attribute(Message m, int depth, const std::set<std::string>& visible) {
    forEach(m, "attribute", [&](std::uint64_t field, int wire, Message& msg) {
      if ((field == 5 || field == 11) && wire == kBytes) return sub(msg, [&](Message t) { tensor(t); });  // t, tensors
      if ((field == 6 || field == 12) && wire == kBytes)
        return sub(msg, [&](Message g) { graph(g, depth + 1, visible); });  // g, graphs
      return msg.skip(wire);
    });
  }

  bool string(Message& m, std::vector<std::string>* out) {
    Message s(nullptr, nullptr);
    if (!m.bytes(&s)) return false;
    out->push_back(s.text());
    return true;
  }

  // The string field `number` of a message (a ValueInfoProto's name).
  std::string nameOf(Message m, std::uint64_t number) {
    std::vector<std::string> found;
    forEach(m, "value info", [&](std::uint64_t field, int wire, Message& msg) {
      if (field == number && wire == kBytes) return string(msg, &found);
      return msg.skip(wire);
    });
    return found.empty() ? std::string() : found.back();
  }

  // Element count from the dims against what the data fields hold: raw_data of the element
  // size times the count, or exactly one typed field, the one ONNX assigns to the data type,
  // holding the count. OpenCV's importer picks a field by the data type (falling back to
  // raw_data) and copies as many elements as the dims say, so any other mix reads past a buffer.
  std::string tensor(Message m) {
    std::uint64_t elements = 1, type = 0, raw = 0;
    std::uint64_t typed[12] = {};  // elements per typed field number (4 float .. 11 uint64)
    std::vector<std::string> name;
    bool has_raw = false, external = false;
    auto dim = [&](std::uint64_t d) {
      if (d > (1ull << 31) || (d && elements > (1ull << 31) / d)) fail("a tensor declares more than 2^31 elements");
      elements *= d;
    };
    auto countPacked = [&](Message& msg, int wire, std::uint64_t field, int fixed) {
      std::uint64_t& n = typed[field];
      if (wire == kVarint || wire == kFixed32 || wire == kFixed64) {  // one unpacked element
        ++n;
        return msg.skip(wire);
      }
      Message s(nullptr, nullptr);
      if (wire != kBytes || !msg.bytes(&s)) return false;
      if (fixed) {
        if (s.size() % static_cast<size_t>(fixed)) return false;
        n += s.size() / static_cast<size_t>(fixed);
        return true;
      }
      std::uint64_t v;
      while (!s.done())
        if (!s.varint(&v))
          return false;
        else
          ++n;
      return true;
    };
    forEach(m, "tensor", [&](std::uint64_t field, int wire, Message& msg) {
      std::uint64_t v = 0;
      switch (field) {
        case 1:  // dims: int64, packed or not
          if (wire == kVarint) {
            if (!msg.varint(&v)) return false;
            dim(v);
            return true;
          } else {
            Message s(nullptr, nullptr);
            if (wire != kBytes || !msg.bytes(&s)) return false;
            while (!s.done())
              if (!s.varint(&v))
                return false;
              else
                dim(v);
            return true;
          }
        case 2: return wire == kVarint && msg.varint(&type);
        case 8: return wire == kBytes && string(msg, &name);
        case 4: return countPacked(msg, wire, field, 4);  // float_data
        case 5: return countPacked(msg, wire, field, 0);  // int32_data
        case 6: ++typed[6]; return msg.skip(wire);        // string_data
        case 7: return countPacked(msg, wire, field, 0);  // int64_data
        case 9: {                                         // raw_data
          Message s(nullptr, nullptr);
          if (wire != kBytes || !msg.bytes(&s)) return false;
          has_raw = true;
          raw = s.size();
          return true;
        }
        case 10: return countPacked(msg, wire, field, 8);  // double_data
        case 11: return countPacked(msg, wire, field, 0);  // uint64_data
        case 14:                                           // data_location: 1 = EXTERNAL
          if (wire != kVarint || !msg.varint(&v)) return false;
          external = v == 1;
          return true;
        default: return msg.skip(wire);
      }
    });
    if (external) fail("a tensor keeps its data in an external file (not supported: embed the weights)");
    int fields = 0;
    std::uint64_t held = 0, field_held = 0;
    for (std::uint64_t f = 4; f < 12; ++f)
      if (typed[f] > 0) ++fields, held = typed[f], field_held = f;
    if (has_raw) {
      if (fields > 0) fail("a tensor holds both raw_data and typed data (" + std::to_string(held) + " elements)");
      const int es = elementSize(type);
      if (es == 0) fail("a tensor has raw data of data type " + std::to_string(type) + ", which has no fixed size");
      if (raw != elements * static_cast<std::uint64_t>(es))
        fail("a tensor declares " + std::to_string(elements) + " elements of " + std::to_string(es) +
             " bytes but holds " + std::to_string(raw) + " bytes");
    } else if (fields > 1) {
      fail("a tensor holds data in " + std::to_string(fields) + " typed fields (ONNX allows one)");
    } else if (held != elements) {
      fail("a tensor declares " + std::to_string(elements) + " elements but holds " + std::to_string(held));
    } else if (fields == 1 && field_held != typedFieldOf(type)) {
      fail("a tensor of data type " + std::to_string(type) + " holds its data in field " + std::to_string(field_held) +
           ", not the one ONNX assigns to that type");
    }
    return name.empty() ? std::string() : name.back();
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(path_ + ": not a well-formed ONNX model (" + what + ")");
  }

  const std::string& path_;
};

}  // namespace

void checkOnnxModel(const std::string& bytes, const std::string& path) {
  if (bytes.empty()) throw Error(path + ": empty model file");
  const auto* p = reinterpret_cast<const std::uint8_t*>(bytes.data());
  Checker(path).model(Message(p, p + bytes.size()));
}

}  // namespace pomona::detect::detail
