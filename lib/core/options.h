// Options that declare themselves: the vocabulary every component uses to list its settings once.
//
// A component's Options struct has one member template that names each field with its
// documentation (units in brackets), and one IsValid that says what makes it valid:
//
//   struct Options {
//     double kp = 40.0;
//     template <class Visitor> void VisitFields(Visitor& v) {
//       v.Field("kp", &kp, "kP > 0 [1/s²]");
//     }
//     bool IsValid(std::string* error) const;   // false: *error names the key, value, bound
//   };
//
// Readers, writers, documentation and run ids walk VisitFields (experiments/config), so they
// cannot disagree with the struct's defaults. `AnyOptions` holds any such struct behind one
// type, which is what lets a config carry one table per registered component without naming
// the components (lib/components/components.h, tuners/registry.h).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tunebench {

// The field types an Options struct may declare. Choice fields are strings from a fixed list
// (enums go through the Choice template below).
class OptionVisitor {
 public:
  virtual ~OptionVisitor() = default;
  virtual void Field(std::string_view key, double* value, std::string_view doc) = 0;
  virtual void Field(std::string_view key, int* value, std::string_view doc) = 0;
  virtual void Field(std::string_view key, std::uint64_t* value, std::string_view doc) = 0;
  virtual void Field(std::string_view key, bool* value, std::string_view doc) = 0;
  virtual void Field(std::string_view key, std::string* value, std::string_view doc) = 0;
  virtual void Field(std::string_view key, std::vector<double>* value, std::string_view doc) = 0;
  virtual void Field(std::string_view key, std::vector<std::string>* value,
                     std::string_view doc) = 0;
  virtual void ChoiceField(std::string_view key, std::string* value,
                           const std::vector<std::string>& allowed, std::string_view doc) = 0;

  // An enum field as one of `choices`' names. A name outside the list is the reader's error
  // (ChoiceField sees the list); the enum keeps its value then.
  template <class E>
  void Choice(std::string_view key, E* value,
              const std::vector<std::pair<std::string, E>>& choices, std::string_view doc) {
    std::string name;
    std::vector<std::string> allowed;
    for (const auto& [n, e] : choices) {
      allowed.push_back(n);
      if (e == *value) name = n;
    }
    ChoiceField(key, &name, allowed, doc);
    for (const auto& [n, e] : choices) {
      if (n == name) *value = e;
    }
  }
};

// Hands an Options struct's VisitFields to any visitor with template Field/Choice members,
// under a key prefix ("kp" → "controller.robust.kp").
template <class Visitor>
class PrefixedOptionVisitor final : public OptionVisitor {
 public:
  PrefixedOptionVisitor(Visitor& v, std::string prefix) : v_(v), prefix_(std::move(prefix)) {}
  void Field(std::string_view k, double* x, std::string_view d) override { v_.Field(Key(k), x, d); }
  void Field(std::string_view k, int* x, std::string_view d) override { v_.Field(Key(k), x, d); }
  void Field(std::string_view k, std::uint64_t* x, std::string_view d) override {
    v_.Field(Key(k), x, d);
  }
  void Field(std::string_view k, bool* x, std::string_view d) override { v_.Field(Key(k), x, d); }
  void Field(std::string_view k, std::string* x, std::string_view d) override {
    v_.Field(Key(k), x, d);
  }
  void Field(std::string_view k, std::vector<double>* x, std::string_view d) override {
    v_.Field(Key(k), x, d);
  }
  void Field(std::string_view k, std::vector<std::string>* x, std::string_view d) override {
    v_.Field(Key(k), x, d);
  }
  void ChoiceField(std::string_view k, std::string* x, const std::vector<std::string>& allowed,
                   std::string_view d) override {
    std::vector<std::pair<std::string, std::string>> choices;
    for (const std::string& a : allowed) choices.emplace_back(a, a);
    v_.Choice(Key(k), x, choices, d);
  }

 private:
  std::string Key(std::string_view k) const {
    return prefix_.empty() ? std::string(k) : prefix_ + "." + std::string(k);
  }
  Visitor& v_;
  std::string prefix_;
};

// One component's options behind one type: copyable (a deep copy), visitable, checkable.
class AnyOptions {
 public:
  AnyOptions() = default;
  template <class O>
  explicit AnyOptions(O options) : impl_(std::make_unique<Holder<O>>(std::move(options))) {}
  AnyOptions(const AnyOptions& other) : impl_(other.impl_ ? other.impl_->Clone() : nullptr) {}
  AnyOptions& operator=(const AnyOptions& other) {
    if (this != &other) impl_ = other.impl_ ? other.impl_->Clone() : nullptr;
    return *this;
  }
  AnyOptions(AnyOptions&&) noexcept = default;
  AnyOptions& operator=(AnyOptions&&) noexcept = default;

  bool empty() const { return impl_ == nullptr; }
  void Visit(OptionVisitor& v) {
    if (impl_) impl_->Visit(v);
  }
  bool IsValid(std::string* error) const { return !impl_ || impl_->IsValid(error); }

  // The struct itself; std::logic_error when it holds another type (a registration bug).
  template <class O>
  const O& As() const {
    const auto* h = dynamic_cast<const Holder<O>*>(impl_.get());
    if (h == nullptr) throw std::logic_error("options hold another type than requested");
    return h->value;
  }
  template <class O>
  O& As() {
    return const_cast<O&>(static_cast<const AnyOptions&>(*this).As<O>());
  }

 private:
  struct Base {
    virtual ~Base() = default;
    virtual std::unique_ptr<Base> Clone() const = 0;
    virtual void Visit(OptionVisitor& v) = 0;
    virtual bool IsValid(std::string* error) const = 0;
  };
  template <class O>
  struct Holder final : Base {
    explicit Holder(O o) : value(std::move(o)) {}
    std::unique_ptr<Base> Clone() const override { return std::make_unique<Holder>(value); }
    void Visit(OptionVisitor& v) override { value.VisitFields(v); }
    bool IsValid(std::string* error) const override { return value.IsValid(error); }
    O value;
  };
  std::unique_ptr<Base> impl_;
};

// Options with no fields (a component with nothing to configure).
struct NoOptions {
  template <class Visitor>
  void VisitFields(Visitor&) {}
  bool IsValid(std::string*) const { return true; }
};

// The options of one family, one table per registered table name ("robust", "arc", ...).
class OptionTables {
 public:
  // The table, inserted from `defaults` when absent.
  AnyOptions& Ensure(const std::string& table, const AnyOptions& defaults) {
    auto it = tables_.find(table);
    if (it == tables_.end()) it = tables_.emplace(table, defaults).first;
    return it->second;
  }
  const AnyOptions* Find(const std::string& table) const {
    const auto it = tables_.find(table);
    return it == tables_.end() ? nullptr : &it->second;
  }
  AnyOptions* Find(const std::string& table) {
    const auto it = tables_.find(table);
    return it == tables_.end() ? nullptr : &it->second;
  }
  void Set(const std::string& table, AnyOptions options) { tables_[table] = std::move(options); }

 private:
  std::map<std::string, AnyOptions> tables_;
};

}  // namespace tunebench
