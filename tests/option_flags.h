// A command line parsed over declared option fields (core/option_cli.h) as a tool's main parses it,
// for tests.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "core/option_cli.h"

namespace legtrack::test {

// `args` (in the order typed) over `options`: --config, then the flags, applied as a main applies them.
template <typename Options>
Options ParseOptionFlags(std::vector<std::string> args, Options options = {}) {
  CLI::App app{"test"};
  const OptionFlags flags(&app, options);
  std::reverse(args.begin(), args.end());  // CLI11 takes them last first
  app.parse(args);
  flags.ApplyTo(&options);
  return options;
}

}  // namespace legtrack::test
