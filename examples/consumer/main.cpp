// A downstream program using the installed dpa: builds a tiny dataset and round-trips it as CSV.
#include <cstdio>

#include <dpa/dpa.hpp>

int main() {
  dpa::TransitionData data(2);
  data.append(0, dpa::State::Zero(2), dpa::State::Ones(2), -1.0);
  auto text = dpa::csv::format_transitions(data);
  auto back = dpa::csv::parse_transitions(text, "memory");
  std::printf("consumer: %ld transition(s), mask size %zu\n", static_cast<long>(back.size()), back.mask(0).size());
  return back.size() == 1 && back.mask(0).size() == 2 ? 0 : 1;
}
