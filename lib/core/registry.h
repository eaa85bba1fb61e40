// A registry of one family of components (systems, constraints, controllers, tuners, ...), as
// Nevergrad's optimizer registry: each entry is {name, description, options table, defaults,
// factory}. Configs name a component by `kind` and set its options in the table; nothing above
// lib/ lists the components of a family.
//
//   Controllers().Add<RobustController::Options>("robust", "τ = μ1 + K w", "robust",
//       [](const RobustController::Options& o, const ControllerContext& c) { ... });
//
// Several names may share one table (the six NLopt algorithms share [tuner.nlopt]); they must
// then declare the same options type. Registration is not thread-safe: register at start-up
// (or in a test before anything reads the registry).
#pragma once

#include <algorithm>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "lib/core/options.h"

namespace tunebench {

// An unknown name: the message lists the registered ones.
class UnknownComponent : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

template <class Product, class... Context>
class Registry {
 public:
  using Factory = std::function<Product(const AnyOptions& options, const Context&... context)>;
  struct Entry {
    std::string name;
    std::string description;  // one line, for `tunebench components` and --print-config
    std::string table;        // the options table: [<family section>.<table>]
    AnyOptions defaults;      // the table's defaults
    Factory make;
  };

  explicit Registry(std::string family) : family_(std::move(family)) {}

  // A component whose factory takes its own options type O.
  template <class O, class Make>
  void Add(std::string name, std::string description, std::string table, Make make,
           O defaults = O{}) {
    Register({std::move(name), std::move(description), std::move(table),
              AnyOptions(std::move(defaults)),
              [make](const AnyOptions& options, const Context&... context) -> Product {
                return make(options.As<O>(), context...);
              }});
  }

  // Throws std::invalid_argument on a name registered twice or an empty name/table.
  void Register(Entry entry) {
    if (entry.name.empty() || entry.table.empty() || !entry.make) {
      throw std::invalid_argument(family_ + " registry: an entry needs a name, a table and a factory");
    }
    if (Find(entry.name) != nullptr) {
      throw std::invalid_argument(family_ + " '" + entry.name + "' is registered twice");
    }
    entries_.push_back(std::move(entry));
  }

  const Entry* Find(std::string_view name) const {
    for (const Entry& e : entries_) {
      if (e.name == name) return &e;
    }
    return nullptr;
  }
  // Throws UnknownComponent naming the family, the name and the registered names.
  const Entry& Get(std::string_view name) const {
    if (const Entry* e = Find(name)) return *e;
    std::string known;
    for (const Entry& e : entries_) known += (known.empty() ? "\"" : ", \"") + e.name + "\"";
    throw UnknownComponent(family_ + " \"" + std::string(name) + "\" is not registered: expected one of " + known);
  }

  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const Entry& e : entries_) out.push_back(e.name);
    return out;
  }
  // One entry per distinct table, in registration order (the first to declare it).
  std::vector<const Entry*> tables() const {
    std::vector<const Entry*> out;
    for (const Entry& e : entries_) {
      if (std::none_of(out.begin(), out.end(), [&](const Entry* o) { return o->table == e.table; })) {
        out.push_back(&e);
      }
    }
    return out;
  }
  const std::vector<Entry>& entries() const { return entries_; }
  const std::string& family() const { return family_; }

 private:
  std::string family_;
  std::vector<Entry> entries_;
};

}  // namespace tunebench
