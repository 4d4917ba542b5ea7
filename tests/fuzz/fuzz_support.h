#pragma once
// Shared by the libFuzzer harnesses and their replay driver: where the fixtures are, and the checks
// a harness makes on what the code under test gives back.

#include <cstdio>
#include <cstdlib>
#include <string>

namespace proprio::fuzz {

/// A failed check is a finding: print it and abort, so libFuzzer keeps the input as a crash and
/// the replay ctest fails.
[[noreturn]] inline void fail(const std::string& what, const std::string& detail) {
  std::fprintf(stderr, "proprio fuzz: %s\n  %s\n", what.c_str(), detail.c_str());
  std::abort();
}

/// The house rule for a refusal of file input: the message names the file and a line in it
/// ("FILE:LINE:"), then says what is wrong.
inline void checkRefusal(const std::string& message, const std::string& file) {
  const std::string prefix = file + ":";
  const size_t p = message.find(prefix);
  if (p == std::string::npos) fail("refusal does not name the file '" + file + "'", message);
  const size_t digit = p + prefix.size();
  if (digit >= message.size() || message[digit] < '1' || message[digit] > '9')
    fail("refusal does not name a line of '" + file + "'", message);
}

}  // namespace proprio::fuzz
