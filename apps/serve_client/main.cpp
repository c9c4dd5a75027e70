// A C++ client of `motion serve` (docs/serve.md): streams a sound file in 40 ms int16 chunks at
// its own rate and prints every motion frame as a CSV line: index,time,values...
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>

#include "libmotion/audio/io.h"
#include "libmotion/serve/client.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: serve_client PORT MODEL AUDIO\n";
    return 2;
  }
  try {
    const auto audio = motion::audio::read_audio(argv[3]);  // [channels, n] in [-1, 1]
    const auto x = audio.samples[0].contiguous();
    const float* p = x.data_ptr<float>();
    const int64_t n = x.size(0), chunk = std::lround(audio.sample_rate * 0.040);
    motion::serve::Client c("127.0.0.1", static_cast<uint16_t>(std::stoi(argv[1])));
    c.start({{"model", argv[2]}, {"format", "int16"}, {"sample_rate", audio.sample_rate}});
    auto print = [](const motion::serve::Frames& f) {
      for (size_t i = 0; i < f.size(); ++i) {
        std::cout << f.index[i] << ',' << std::setprecision(9) << f.time[i];
        for (int64_t d = 0; d < f.dim; ++d) std::cout << ',' << f.values[i * f.dim + d];
        std::cout << '\n';
      }
    };
    std::vector<int16_t> pcm;
    for (int64_t pos = 0; pos < n; pos += chunk) {
      pcm.clear();
      for (int64_t i = pos; i < std::min(pos + chunk, n); ++i)
        pcm.push_back(static_cast<int16_t>(std::clamp<long>(std::lround(p[i] * 32768.0f), -32768, 32767)));
      print(c.send_int16(pcm.data(), pcm.size()));
    }
    print(c.end());
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "serve_client: " << e.what() << '\n';
    return 1;
  }
}
