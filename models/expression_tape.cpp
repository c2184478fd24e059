#include "bomhe/models/expression_tape.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>

namespace bomhe::symbolic {

namespace {
const char* op_name(Op op) {
  switch (op) {
    case Op::neg:
      return "neg";
    case Op::add:
      return "add";
    case Op::sub:
      return "sub";
    case Op::mul:
      return "mul";
    case Op::div:
      return "div";
    default:
      return function_name(op);
  }
}

std::string hex(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}
}  // namespace

ExpressionTape::ExpressionTape(const ExpressionGraph& g, const std::vector<Id>& roots,
                               const std::vector<std::vector<Id>>& inputs, const std::vector<Id>& parameters) {
  std::unordered_map<Id, int> slot;
  std::unordered_map<Id, int> parameter_index;
  int next = 0;
  for (const auto& block : inputs) {
    block_sizes_.push_back(static_cast<int>(block.size()));
    for (Id v : block) slot.emplace(v, next++);
  }
  for (std::size_t i = 0; i < parameters.size(); ++i) parameter_index.emplace(parameters[i], static_cast<int>(i));
  preset_offset_ = next;

  const std::vector<Id> order = g.postorder(roots);
  std::unordered_map<Id, bool> runtime;  // depends on an input block
  std::vector<Id> preset_nodes, runtime_nodes;
  for (Id n : order) {
    const Node& nd = g.node(n);
    bool rt = false;
    if (nd.op == Op::variable) {
      if (slot.count(n)) {
        runtime.emplace(n, true);
        continue;
      }
      if (!parameter_index.count(n))
        throw InvalidInput("ExpressionTape: variable \"" + g.variable_name(nd.a) +
                           "\" is neither an input nor a parameter");
    } else if (nd.op != Op::constant) {
      rt = runtime.at(nd.a) || (nd.b >= 0 && runtime.at(nd.b));
    }
    runtime.emplace(n, rt);
    (rt ? runtime_nodes : preset_nodes).push_back(n);
  }
  for (Id n : preset_nodes) slot.emplace(n, next++);
  preset_size_ = next - preset_offset_;
  for (Id n : runtime_nodes) slot.emplace(n, next++);
  frame_size_ = next;

  auto instr = [&](Id n) {
    const Node& nd = g.node(n);
    return Instr{nd.op, slot.at(n), slot.at(nd.a), nd.b >= 0 ? slot.at(nd.b) : 0};
  };
  for (Id n : preset_nodes) {
    const Node& nd = g.node(n);
    if (nd.op == Op::constant)
      preset_constants_.push_back({slot.at(n), nd.value});
    else if (nd.op == Op::variable)
      preset_parameters_.push_back({slot.at(n), parameter_index.at(n)});
    else
      preset_code_.push_back(instr(n));
  }
  for (Id n : runtime_nodes) code_.push_back(instr(n));
  for (Id r : roots) output_slots_.push_back(slot.at(r));
}

std::vector<double> ExpressionTape::preset(const std::vector<double>& p) const {
  std::vector<double> frame(static_cast<std::size_t>(frame_size_), 0.0);
  for (const auto& [s, v] : preset_constants_) frame[static_cast<std::size_t>(s)] = v;
  for (const auto& [s, i] : preset_parameters_) {
    if (i >= static_cast<int>(p.size())) throw InvalidInput("ExpressionTape::preset: too few parameter values");
    frame[static_cast<std::size_t>(s)] = p[static_cast<std::size_t>(i)];
  }
  for (const Instr& in : preset_code_)
    frame[static_cast<std::size_t>(in.out)] =
        apply(in.op, frame[static_cast<std::size_t>(in.a)], frame[static_cast<std::size_t>(in.b)]);
  return std::vector<double>(frame.begin() + preset_offset_, frame.begin() + preset_offset_ + preset_size_);
}

void ExpressionTape::evaluate(const double* const* blocks, const double* preset, double* out) const {
  // One frame per thread, shared by every tape: a model may be used by estimators on several threads.
  static thread_local std::vector<double> frame;
  if (frame.size() < static_cast<std::size_t>(frame_size_)) frame.resize(static_cast<std::size_t>(frame_size_));
  double* s = frame.data();
  int offset = 0;
  for (std::size_t b = 0; b < block_sizes_.size(); ++b) {
    std::copy(blocks[b], blocks[b] + block_sizes_[b], s + offset);
    offset += block_sizes_[b];
  }
  std::copy(preset, preset + preset_size_, s + preset_offset_);
  // The same arithmetic as symbolic::apply (tests/test_symbolic_model.cpp checks every operation).
  for (const Instr& in : code_) {
    const double a = s[in.a];
    double& o = s[in.out];
    switch (in.op) {
      case Op::add:
        o = a + s[in.b];
        break;
      case Op::sub:
        o = a - s[in.b];
        break;
      case Op::mul:
        o = a * s[in.b];
        break;
      case Op::div:
        o = a / s[in.b];
        break;
      case Op::neg:
        o = -a;
        break;
      default:
        o = apply(in.op, a, s[in.b]);
        break;
    }
  }
  for (std::size_t i = 0; i < output_slots_.size(); ++i) out[i] = s[output_slots_[i]];
}

std::string ExpressionTape::listing() const {
  std::string s = "blocks";
  for (int b : block_sizes_) s += " " + std::to_string(b);
  s += "\npreset " + std::to_string(preset_offset_) + " " + std::to_string(preset_size_) + "\n";
  for (const auto& [slot, v] : preset_constants_) s += "s" + std::to_string(slot) + " = const " + hex(v) + "\n";
  for (const auto& [slot, i] : preset_parameters_)
    s += "s" + std::to_string(slot) + " = parameter " + std::to_string(i) + "\n";
  auto line = [&](const Instr& in) {
    s += "s" + std::to_string(in.out) + " = " + op_name(in.op) + " s" + std::to_string(in.a);
    if (is_binary(in.op)) s += " s" + std::to_string(in.b);
    s += "\n";
  };
  for (const Instr& in : preset_code_) line(in);
  s += "run\n";
  for (const Instr& in : code_) line(in);
  s += "outputs";
  for (int o : output_slots_) s += " s" + std::to_string(o);
  return s + "\n";
}

}  // namespace bomhe::symbolic
