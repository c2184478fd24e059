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
                               const std::vector<std::vector<Id>>& inputs,
                               const std::vector<Id>& parameters) {
  std::unordered_map<Id, int> slot;
  std::unordered_map<Id, int> parameter_index;
  int next = 0;
  for (const auto& block : inputs) {
    block_sizes_.push_back(static_cast<int>(block.size()));
    for (Id v : block) slot.emplace(v, next++);
  }
  for (std::size_t i = 0; i < parameters.size(); ++i)
    parameter_index.emplace(parameters[i], static_cast<int>(i));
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

  for (Id n : preset_nodes) {
    const Node& nd = g.node(n);
    if (nd.op == Op::constant)
      preset_constants_.push_back({slot.at(n), nd.value});
    else if (nd.op == Op::variable)
      preset_parameters_.push_back({slot.at(n), parameter_index.at(n)});
    else
      preset_code_.push_back(
          Instr{Code::other, nd.op, slot.at(n), slot.at(nd.a), nd.b >= 0 ? slot.at(nd.b) : 0, 0, 0});
  }

  // Fusion: a run-time product used exactly once (not an output), by a run-time sum, difference,
  // product or negation, is computed inside that instruction. A node that absorbed a product is not
  // absorbed itself.
  std::unordered_map<Id, int> uses;
  for (Id n : runtime_nodes) {
    const Node& nd = g.node(n);
    ++uses[nd.a];
    if (nd.b >= 0) ++uses[nd.b];
  }
  for (Id r : roots) uses[r] += 2;  // an output's slot must be written
  std::unordered_map<Id, char> absorbed, absorbs;
  auto plain_product = [&](Id c) {
    const Node& nd = g.node(c);
    return nd.op == Op::mul && runtime.at(c) && uses[c] == 1 && !absorbs.count(c);
  };
  for (Id n : runtime_nodes) {
    const Node& nd = g.node(n);
    if (nd.op != Op::add && nd.op != Op::sub && nd.op != Op::mul && nd.op != Op::neg) continue;
    const bool pa = plain_product(nd.a);
    const bool pb = nd.op != Op::neg && nd.op != Op::mul && plain_product(nd.b);
    if (pa) absorbed[nd.a] = 1;
    if (pb) absorbed[nd.b] = 1;
    if (pa || pb) absorbs[n] = 1;
  }
  auto s_of = [&](Id id) { return static_cast<std::int32_t>(slot.at(id)); };
  for (Id n : runtime_nodes) {
    if (absorbed.count(n)) continue;
    const Node& nd = g.node(n);
    Instr in{Code::other, nd.op, s_of(n), s_of(nd.a), nd.b >= 0 ? s_of(nd.b) : 0, 0, 0};
    const bool fa = absorbed.count(nd.a) > 0, fb = nd.b >= 0 && absorbed.count(nd.b) > 0;
    const Node& na = g.node(nd.a);
    switch (nd.op) {
      case Op::add:
      case Op::sub: {
        const bool add = nd.op == Op::add;
        if (fa && fb) {
          const Node& nb = g.node(nd.b);
          in = Instr{add ? Code::dot2 : Code::dot2sub,
                     nd.op,
                     s_of(n),
                     s_of(na.a),
                     s_of(na.b),
                     s_of(nb.a),
                     s_of(nb.b)};
        } else if (fa) {
          in = Instr{add ? Code::madd : Code::msub, nd.op, s_of(n), s_of(na.a), s_of(na.b), s_of(nd.b), 0};
        } else if (fb) {
          const Node& nb = g.node(nd.b);
          // c + a·b is a·b + c exactly (addition commutes in IEEE arithmetic).
          in = Instr{add ? Code::madd : Code::nmsub, nd.op, s_of(n), s_of(nb.a), s_of(nb.b), s_of(nd.a), 0};
        } else {
          in.code = add ? Code::add : Code::sub;
        }
        break;
      }
      case Op::mul:
        if (fa)
          in = Instr{Code::mul3, nd.op, s_of(n), s_of(na.a), s_of(na.b), s_of(nd.b), 0};
        else
          in.code = Code::mul;
        break;
      case Op::neg:
        if (fa)
          in = Instr{Code::negmul, nd.op, s_of(n), s_of(na.a), s_of(na.b), 0, 0};
        else
          in.code = Code::neg;
        break;
      case Op::div:
        in.code = Code::div;
        break;
      default:
        break;
    }
    code_.push_back(in);
  }
  for (Id r : roots) output_slots_.push_back(slot.at(r));
}

std::vector<double> ExpressionTape::preset(const std::vector<double>& p) const {
  std::vector<double> frame(static_cast<std::size_t>(frame_size_), 0.0);
  for (const auto& [s, v] : preset_constants_) frame[static_cast<std::size_t>(s)] = v;
  for (const auto& [s, i] : preset_parameters_) {
    if (i >= static_cast<int>(p.size()))
      throw InvalidInput("ExpressionTape::preset: too few parameter values");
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
  if (frame.size() < static_cast<std::size_t>(frame_size_))
    frame.resize(static_cast<std::size_t>(frame_size_));
  double* s = frame.data();
  int offset = 0;
  for (std::size_t b = 0; b < block_sizes_.size(); ++b) {
    std::copy(blocks[b], blocks[b] + block_sizes_[b], s + offset);
    offset += block_sizes_[b];
  }
  std::copy(preset, preset + preset_size_, s + preset_offset_);
  // The same arithmetic as symbolic::apply, each product rounded before it is added
  // (tests/models/test_symbolic_model.cpp checks every operation and form). With GCC and Clang each
  // instruction jumps straight to the next one's code (labels as values): one indirect branch per
  // instruction, which the processor predicts far better than a shared switch.
  const Instr* in = code_.data();
  const Instr* const end = in + code_.size();
#if defined(__GNUC__)
#define BOMHE_TAPE_CASE(name) L_##name:
#define BOMHE_TAPE_NEXT       \
  if (++in == end) goto done; \
  goto* labels[static_cast<int>(in->code)];
  static const void* const labels[] = {&&L_add,     &&L_sub,  &&L_mul,   &&L_div,   &&L_neg,
                                       &&L_other,   &&L_madd, &&L_msub,  &&L_nmsub, &&L_dot2,
                                       &&L_dot2sub, &&L_mul3, &&L_negmul};
  if (in == end) goto done;
  goto* labels[static_cast<int>(in->code)];
#else
#define BOMHE_TAPE_CASE(name) case Code::name:
#define BOMHE_TAPE_NEXT break;
  for (; in != end; ++in) switch (in->code) {
#endif
  BOMHE_TAPE_CASE(add) s[in->out] = s[in->a] + s[in->b];
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(sub) s[in->out] = s[in->a] - s[in->b];
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(mul) s[in->out] = s[in->a] * s[in->b];
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(div) s[in->out] = s[in->a] / s[in->b];
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(neg) s[in->out] = -s[in->a];
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(other) s[in->out] = apply(in->op, s[in->a], s[in->b]);
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(madd) {
    const double p = s[in->a] * s[in->b];
    s[in->out] = p + s[in->c];
  }
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(msub) {
    const double p = s[in->a] * s[in->b];
    s[in->out] = p - s[in->c];
  }
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(nmsub) {
    const double p = s[in->a] * s[in->b];
    s[in->out] = s[in->c] - p;
  }
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(dot2) {
    const double p = s[in->a] * s[in->b], q = s[in->c] * s[in->d];
    s[in->out] = p + q;
  }
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(dot2sub) {
    const double p = s[in->a] * s[in->b], q = s[in->c] * s[in->d];
    s[in->out] = p - q;
  }
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(mul3) {
    const double p = s[in->a] * s[in->b];
    s[in->out] = p * s[in->c];
  }
  BOMHE_TAPE_NEXT
  BOMHE_TAPE_CASE(negmul) {
    const double p = s[in->a] * s[in->b];
    s[in->out] = -p;
  }
  BOMHE_TAPE_NEXT
#if defined(__GNUC__)
done:
#else
    }
#endif
#undef BOMHE_TAPE_CASE
#undef BOMHE_TAPE_NEXT
  for (std::size_t i = 0; i < output_slots_.size(); ++i) out[i] = s[output_slots_[i]];
}

std::string ExpressionTape::listing() const {
  std::string s = "blocks";
  for (int b : block_sizes_) s += " " + std::to_string(b);
  s += "\npreset " + std::to_string(preset_offset_) + " " + std::to_string(preset_size_) + "\n";
  for (const auto& [slot, v] : preset_constants_)
    s += "s" + std::to_string(slot) + " = const " + hex(v) + "\n";
  for (const auto& [slot, i] : preset_parameters_)
    s += "s" + std::to_string(slot) + " = parameter " + std::to_string(i) + "\n";
  auto line = [&](const Instr& in) {
    static const char* const fused[] = {"add",  "sub",   "mul",  "div",     "neg",  "",      "madd",
                                        "msub", "nmsub", "dot2", "dot2sub", "mul3", "negmul"};
    const int arity = in.code == Code::other                              ? (is_binary(in.op) ? 2 : 1)
                      : in.code == Code::neg                              ? 1
                      : in.code == Code::negmul || in.code <= Code::div   ? 2
                      : in.code == Code::dot2 || in.code == Code::dot2sub ? 4
                                                                          : 3;
    s += "s" + std::to_string(in.out) + " = " +
         (in.code == Code::other ? op_name(in.op) : fused[static_cast<int>(in.code)]);
    const std::int32_t operands[] = {in.a, in.b, in.c, in.d};
    for (int k = 0; k < arity; ++k) s += " s" + std::to_string(operands[k]);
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
