// mocast: the codec command-line program. Results on stdout, errors on stderr,
// exit codes 0 ok, 1 usage, 2 bad input.
#include <iostream>

#include "codec/cli/commands.h"
#include "common/main_guard.h"

static int main_body(int argc, char** argv) {
  using namespace mocast::cli;
  CLI::App app{"mocast: motion-aware compression of mesh animation sequences"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(MOCAST_VERSION));

  CommandRunner run;
  for (CommandFactory factory : {&add_info_command, &add_convert_command, &add_eval_command, &add_encode_command,
                                    &add_decode_command, &add_analyze_command, &add_similar_command}) {
    factory(app, run);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }
  return run ? run() : kExitUsage;
}

int main(int argc, char** argv) {
  return mocast::run_guarded("mocast", [&] { return main_body(argc, argv); });
}
