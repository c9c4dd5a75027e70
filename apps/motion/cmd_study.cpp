// `motion study`: the subjective studies of thesis §4.5.2 (docs/study.md) — build a study's
// viewer pages, serve it to raters, export the answers, analyse them.
#include <filesystem>
#include <memory>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/study/analysis.h"
#include "libmotion/study/app.h"
#include "libmotion/study/definition.h"
#include "libmotion/study/store.h"

namespace {

namespace st = motion::study;

struct Opts {
  std::string study, db, csv, out;
  st::ServeOptions serve;
};

std::string db_of(const Opts& o, const st::Study& s) { return o.db.empty() ? s.folder + "/answers.sqlite" : o.db; }

int build(const Opts& o) {
  const auto s = st::load_study(o.study);
  const int64_t written = st::build_pages(s);
  motion::app::print_json({{"study", s.name}, {"clips", s.clips.size()}, {"pages_written", written},
                           {"pages", s.folder + "/pages"}});
  return 0;
}

int serve(const Opts& o) {
  auto s = st::load_study(o.study);
  st::build_pages(s);  // pages already built are kept; a study written by a recipe serves at once
  st::StudyApp app(std::move(s), o.db);
  st::serve_study(app, o.serve);
  return 0;
}

int export_csv(const Opts& o) {
  const auto s = st::load_study(o.study, false);
  const std::string db = db_of(o, s);
  if (!std::filesystem::exists(db)) throw motion::IoError(db, "no answers database");
  st::Store store(db);
  const auto rows = store.answers();
  st::write_answers_csv(o.out, rows);
  motion::app::print_json({{"study", s.name}, {"rows", rows.size()}, {"out", o.out}});
  return 0;
}

int analyse(const Opts& o) {
  const auto s = st::load_study(o.study, false);
  const auto rows = st::read_answers_csv(o.csv);
  const auto a = st::analyse(s, rows);
  st::write_analysis(a, s, o.out);
  motion::app::print_json({{"study", s.name}, {"raters", a.raters.size()}, {"excluded", a.excluded.size()},
                           {"results", o.out + "/results.md"}});
  return 0;
}

motion::app::Registrar reg(
    "study", "Subjective studies: build the pages, serve them to raters, export and analyse the answers",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Opts>();
      sub.require_subcommand(1);
      auto* b = sub.add_subcommand("build", "Write the viewer pages of a study (once; kept when present)");
      b->add_option("--study", o->study, "Study definition (YAML)")->required();
      auto* v = sub.add_subcommand("serve", "Serve a study to raters over HTTP (loopback by default; builds missing pages first)");
      v->add_option("--study", o->study, "Study definition (YAML)")->required();
      v->add_option("--db", o->db, "Answers database (default: answers.sqlite beside the study)");
      v->add_option("--host", o->serve.host, "Address to bind (default 127.0.0.1)");
      v->add_option("--port", o->serve.port, "Port (default 8080; 0: any free port)");
      v->add_option("--max-connections", o->serve.max_connections, "Open connections at most (default 64)");
      auto* e = sub.add_subcommand("export", "Write the answers as CSV");
      e->add_option("--study", o->study, "Study definition (YAML)")->required();
      e->add_option("--db", o->db, "Answers database (default: answers.sqlite beside the study)");
      e->add_option("--out", o->out, "Output CSV")->required();
      auto* a = sub.add_subcommand("analyse", "Statistics, tables and figures of the answers");
      a->add_option("csv", o->csv, "Answers CSV (motion study export)")->required();
      a->add_option("--study", o->study, "Study definition (YAML): the pairs and the attention check")->required();
      a->add_option("--out", o->out, "Output folder (results.md, results.json, mushra.svg, ab.svg)")->required();
      return [o, b, v, e, a] {
        if (b->parsed()) return build(*o);
        if (v->parsed()) return serve(*o);
        if (e->parsed()) return export_csv(*o);
        if (a->parsed()) return analyse(*o);
        throw motion::UsageError("motion study: build, serve, export or analyse");
      };
    });
}  // namespace
