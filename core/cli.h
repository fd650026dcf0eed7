// The one catch site for InputError: every executable's main is
//   int main(int argc, char** argv) { return legtrack::RunMain([&] { return Run(argc, argv); }); }
// RunMain prints "error: <message>" and returns kExitInputError for bad input, and kExitFailure for
// any other exception. Command-line parsing uses CLI11 (Debian libcli11-dev) in the apps themselves.
#pragma once

#include <functional>
#include <string>

namespace legtrack {

constexpr int kExitInputError = 2;
constexpr int kExitFailure = 1;

int RunMain(const std::function<int()>& body);

// Program version, "legtrack <major.minor.patch>", written beside every output.
std::string VersionString();

}  // namespace legtrack
