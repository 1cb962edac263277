/// @file errors.h
/// @brief The one exception family of the Saucepan core. The bindings map each type to a Python built-in in one
///        table (cpp/bindings/module.cpp); messages always name the field, the value and what is allowed.
#pragma once

#include <atomic>
#include <stdexcept>
#include <string>

namespace saucepan {

/// @brief Base of every error the core throws on purpose.
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& msg) : std::runtime_error(msg) {}
};

/// @brief A value lies outside what a model or a function accepts (maps to Python's ValueError).
class DomainError : public Error {
public:
    explicit DomainError(const std::string& msg) : Error(msg) {}
};

/// @brief A file could not be read or written (maps to Python's OSError).
class IoError : public Error {
public:
    explicit IoError(const std::string& msg) : Error(msg) {}
};

/// @brief A long operation stopped because it was asked to (a CancelToken or the simulation's cancel flag): maps to
///        Python's saucepan._core.Cancelled. Whatever the operation was building is discarded; a file it was writing
///        is left under its temporary name only, never renamed into place.
class Cancelled : public Error {
public:
    explicit Cancelled(const std::string& msg) : Error(msg) {}
};

/// @brief A request to stop, set from any thread (the main thread of a process that took SIGINT or SIGTERM, a UI)
///        and polled by the thread that works: the surfacing, the writers and the mesh voxelisation check it often
///        enough to stop within a fraction of a second (docs/scenes.md, "Stopping a bake").
class CancelToken {
public:
    void cancel() noexcept { mFlag.store(true, std::memory_order_relaxed); }
    void reset() noexcept { mFlag.store(false, std::memory_order_relaxed); }
    bool cancelled() const noexcept { return mFlag.load(std::memory_order_relaxed); }

private:
    std::atomic<bool> mFlag{false};
};

/// @brief Whether @a token (may be null: never) asks to stop.
inline bool stopRequested(const CancelToken* token) noexcept { return token && token->cancelled(); }

/// @brief Throws Cancelled ("<what>: cancelled") if @a token (may be null) asks to stop.
inline void checkCancel(const CancelToken* token, const char* what)
{
    if (stopRequested(token)) throw Cancelled(std::string(what) + ": cancelled");
}

namespace internal {
/// @brief Shortest round-trip text for a double, for error messages.
std::string fmt(double v);
} // namespace internal

} // namespace saucepan
