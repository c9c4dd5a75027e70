// Exact t-SNE on clearly separated clusters, judged by scikit-learn's trustworthiness and by
// nearest-neighbour labels in the embedding (an independent reference, not our own output).
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/scratch_dir.h"
#include "common/reference_tools.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/tsne.h"

using namespace motion::eval;
namespace fs = std::filesystem;

TEST_CASE("t-SNE separates clearly separated clusters", "[tsne]") {
  torch::manual_seed(0);
  const int64_t per = 40, k = 3, D = 10;
  auto centres = torch::randn({k, D}, torch::kFloat64) * 10;
  auto x = torch::cat({torch::randn({per, D}, torch::kFloat64) + centres[0],
                       torch::randn({per, D}, torch::kFloat64) + centres[1],
                       torch::randn({per, D}, torch::kFloat64) + centres[2]});
  TsneOptions o;
  o.perplexity = 15;
  o.iterations = 500;
  auto r = tsne(x, o);
  REQUIRE(r.embedding.sizes() == torch::IntArrayRef({3 * per, 2}));
  CHECK(r.indices.size() == static_cast<size_t>(3 * per));
  CHECK(std::isfinite(r.kl));
  CHECK(r.kl < 1.0);

  // 1-nearest-neighbour labels in the embedding all agree with the clusters.
  auto e = r.embedding;
  auto d = torch::cdist(e, e) + torch::eye(3 * per, torch::kFloat64) * 1e9;
  auto nn = d.argmin(1);
  int64_t agree = 0;
  for (int64_t i = 0; i < 3 * per; ++i) agree += (nn[i].item<int64_t>() / per) == (i / per);
  CHECK(agree == 3 * per);

  // scikit-learn's trustworthiness of the embedding.
  if (!motion::test::require_tool(motion::test::python_has(MOTION_PYTHON, "numpy sklearn"),
                                  "numpy and scikit-learn (" + std::string(MOTION_PYTHON) + ")"))
    return;
  auto dir = ::motion::testing::scratch_path("tsne");
  fs::create_directories(dir);
  motion::core::write_npy((dir / "x.npy").string(), x);
  motion::core::write_npy((dir / "y.npy").string(), e);
  const std::string script = (dir / "t.py").string();
  {
    std::ofstream s(script);
    s << "import sys, numpy as np\nfrom sklearn.manifold import trustworthiness\n"
         "d = sys.argv[1]\nx = np.load(d + '/x.npy'); y = np.load(d + '/y.npy')\n"
         "open(d + '/t.txt', 'w').write('%.6f' % trustworthiness(x, y, n_neighbors=5))\n";
  }
  const std::string cmd = std::string(MOTION_PYTHON) + " " + script + " " + dir.string();
  REQUIRE(std::system(cmd.c_str()) == 0);
  double trust = 0;
  std::ifstream((dir / "t.txt").string()) >> trust;
  CHECK(trust > 0.9);
  fs::remove_all(dir);

  auto fig = tsne_figure(e, std::vector<int64_t>(3 * per, 0), {"all"});
  CHECK(fig.svg().find("<circle") != std::string::npos);
}

TEST_CASE("t-SNE subsamples and refuses bad input", "[tsne]") {
  torch::manual_seed(1);
  TsneOptions o;
  o.max_points = 50;
  o.perplexity = 10;
  o.iterations = 50;
  auto r = tsne(torch::randn({400, 4}), o);
  CHECK(r.embedding.size(0) == 50);
  CHECK(std::is_sorted(r.indices.begin(), r.indices.end()));
  CHECK(r.indices.back() < 400);
  CHECK_THROWS_AS(tsne(torch::randn({10, 3}), TsneOptions{}), motion::ShapeError);  // perplexity 30 ≥ n − 1
  CHECK_THROWS_AS(tsne(torch::randn({10}), TsneOptions{}), motion::ShapeError);
}
