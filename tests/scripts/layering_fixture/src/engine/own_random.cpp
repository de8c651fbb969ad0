// A generator with its own standard-library stream: refused (one random stream, core/random.hpp).
#include <random>
double jitter(unsigned seed) { std::mt19937_64 gen(seed); return static_cast<double>(gen()); }
