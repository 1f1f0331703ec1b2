// `mvpose synth --config configs/data/small.yaml --out data/synth-small [key=value ...]`:
// generates the framework's own multi-view dataset (lib/synth/generator.h).

#include <spdlog/spdlog.h>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <memory>

#include "command.h"
#include "commands.h"
#include "core/error.h"
#include "core/options.h"
#include "synth/generator.h"

namespace mvpose::apps {
void setup_synth(CLI::App& app) {
  auto* command = app.add_subcommand(
      "synth", "Generate a synthetic multi-view human dataset (mvpose's plain format)");
  auto args = std::make_shared<ConfigArgs>();
  auto out = std::make_shared<std::string>();
  add_config_options(command, *args);
  command->add_option("--out,-o", *out, "Dataset folder to create (must not exist)");
  command->callback([args, out] {
    core::Schema schema;
    core::declare_options<synth::SynthOptions>(schema);
    const auto config = resolve_config(schema, *args);
    if (!config) return;
    if (out->empty()) throw Error("synth: --out DIR is required (the dataset folder to create)");
    const auto options = core::read_options<synth::SynthOptions>(*config);
#ifdef __GLIBC__
    // Every rendered view allocates and frees some 20 MB of image buffers. By default glibc maps
    // buffers that large afresh and returns freed heap tops to the system, so each view pays for
    // thousands of page faults on zeroed pages (measured: 4x the time of the whole run). Keep
    // them in the heap and keep the heap.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
    const auto summary = synth::generate_dataset(options, *out, config->to_yaml(false));
    spdlog::info(
        "synth: {} frames, {} images in {:.1f} s -> {} ({:.1f}% of in-image joint views "
        "hidden by a nearer surface)",
        summary.frames, summary.images, summary.seconds, *out,
        summary.joint_views > 0 ? 100.0 * summary.hidden_joint_views / summary.joint_views : 0.0);
  });
}

}  // namespace mvpose::apps
