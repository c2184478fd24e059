#pragma once
// A flat instruction tape compiled from nodes of an expression graph (expression.hpp): what a symbolic
// model evaluates at run time, without the graph, allocation or recursion.
//
// Frame layout (one array of doubles per evaluation, kept per thread):
//   [ input blocks | preset | temporaries ]
// The input blocks are the variables passed at every evaluation (x; then u, or multipliers), the
// preset holds the constants, the parameters and every node that depends on nothing else (computed
// once per parameter vector by preset(), then copied in), and each remaining node reachable from the
// roots is one instruction, in the graph's post-order (operands before their users, in argument
// order), so the tape depends only on the structure of the roots, not on how the graph was built.
// Instructions compute exactly the graph's operation (symbolic::apply), so a tape and constant
// folding agree to the last bit. A product used once, by a sum, a difference or another product, is
// fused into that instruction (a·b + c, a·b − c, c − a·b, a·b ± c·d, (a·b)·c, −(a·b)): fewer
// dispatches, the same two roundings (no fused multiply-add).

#include <cstdint>
#include <string>
#include <vector>

#include "bomhe/models/expression.hpp"

namespace bomhe::symbolic {

class ExpressionTape {
 public:
  ExpressionTape() = default;
  // roots: the outputs, in order. inputs: one list of variable nodes per input block. parameters:
  // variable nodes whose values preset() takes. Every variable reachable from the roots must be in
  // one of them (InvalidInput otherwise).
  ExpressionTape(const ExpressionGraph& graph, const std::vector<Id>& roots,
                 const std::vector<std::vector<Id>>& inputs, const std::vector<Id>& parameters);

  // The preset block for parameter values p (one per entry of `parameters`).
  std::vector<double> preset(const std::vector<double>& p) const;

  // out[i] = root i at the inputs: blocks[b] points to inputs[b].size() values. Allocates nothing
  // once this thread's frame has grown to the largest tape it has run.
  void evaluate(const double* const* blocks, const double* preset, double* out) const;

  int outputs() const { return static_cast<int>(output_slots_.size()); }
  int instructions() const { return static_cast<int>(code_.size()); }
  int frame_size() const { return frame_size_; }
  // One line per instruction ("s7 = mul s3 s5"), the preset program and the output slots, constants
  // in hexadecimal floating point: equal listings are equal tapes.
  std::string listing() const;

 private:
  // The tape's own operation codes: the graph's operations and the fused forms.
  enum class Code : std::uint8_t {
    add,
    sub,
    mul,
    div,
    neg,
    other,    // other: symbolic::apply(op, a, b)
    madd,     // a·b + c
    msub,     // a·b − c
    nmsub,    // c − a·b
    dot2,     // a·b + c·d
    dot2sub,  // a·b − c·d
    mul3,     // (a·b)·c
    negmul,   // −(a·b)
  };
  struct Instr {
    Code code;
    Op op;  // for Code::other
    std::int32_t out, a, b, c, d;
  };
  std::vector<int> block_sizes_;
  int preset_offset_ = 0, preset_size_ = 0, frame_size_ = 0;
  std::vector<Instr> code_;         // run time
  std::vector<Instr> preset_code_;  // preset(): slots relative to the frame, over the preset block
  std::vector<std::pair<int, double>> preset_constants_;  // (slot, value)
  std::vector<std::pair<int, int>> preset_parameters_;    // (slot, index into p)
  std::vector<int> output_slots_;
};

}  // namespace bomhe::symbolic
