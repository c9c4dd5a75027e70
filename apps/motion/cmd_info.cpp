// `motion info`: versions, the BLAS library actually loaded, thread settings.
#include <torch/torch.h>

#include "command.h"
#include "libmotion/core/allocator.h"
#include "libmotion/core/threads.h"
#include "libmotion/core/version.h"

namespace {

motion::app::Registrar reg("info", "Print versions, the loaded BLAS and thread settings as JSON",
                           [](CLI::App&) -> motion::app::Runner {
                             return [] {
                               // A matmul makes sure the BLAS is loaded before it is reported.
                               auto a = torch::ones({64, 64});
                               (void)a.mm(a);
                               nlohmann::json j;
                               j["libmotion"] = motion::kVersion;
                               j["torch"] = TORCH_VERSION;
                               j["blas"] = motion::core::loaded_blas_name();
                               j["blas_path"] = motion::core::loaded_blas_path();
                               j["allocator"] = motion::core::allocator_summary();
                               j["threads"] = {{"intra_op", torch::get_num_threads()},
                                               {"inter_op", torch::get_num_interop_threads()},
                                               {"optimizer", motion::core::optimizer_threads()},
                                               {"elementwise", motion::core::elementwise_threads()}};
                               motion::app::print_json(j);
                               return 0;
                             };
                           });

}  // namespace
