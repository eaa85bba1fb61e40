// Tuners by name: configs and the CLI pick a tuner with a string, and a new tuner plugs in with
// one Register call (see README "Adding a tuner").
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "tuners/tuner.h"

namespace tunebench {

using TunerFactory = std::function<std::unique_ptr<Tuner>(const Config& config)>;

class TunerRegistry {
 public:
  // The registry with every built-in tuner.
  static TunerRegistry& Global();

  void Register(const std::string& name, const std::string& description, TunerFactory factory);
  // Throws std::invalid_argument naming the unknown name and the known ones.
  std::unique_ptr<Tuner> Create(const std::string& name, const Config& config) const;
  // Create, and check that the tuner accepts the gain space (dimension, names): ConfigError
  // before anything runs.
  std::unique_ptr<Tuner> CreateFor(const std::string& name, const Config& config,
                                   const GainBox& box) const;
  std::vector<std::string> names() const;
  std::string description(const std::string& name) const;

 private:
  struct Entry {
    std::string name, description;
    TunerFactory factory;
  };
  std::vector<Entry> entries_;
};

}  // namespace tunebench
