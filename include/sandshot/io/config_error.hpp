#pragma once
#include <stdexcept>

namespace sandshot::io {

// Error in an input file (a case, an observations file, a catalogue): what() reads
// "FILE: key 'a.b.c' (line N): reason"; a file with several mistakes gives one ConfigError whose
// message lists them all, one per line in file order (io/checked_yaml.hpp).
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sandshot::io
