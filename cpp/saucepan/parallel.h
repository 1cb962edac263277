/// @file parallel.h
/// @brief How an error leaves an OpenMP loop: it may not. An exception that escapes an OpenMP structured block (a
///        parallel region or one iteration of a worksharing loop) calls std::terminate, and the process dies of
///        SIGABRT with "terminate called ..." instead of reporting the error. Every parallel loop whose body can
///        throw (one of our errors, or std::bad_alloc from an allocation) runs its body through FirstError::guard,
///        and the thread that started the loop rethrows the first error once every thread has left it.
///
///        The loops that only do arithmetic on arrays sized before them (the pressure solve's kernels, the
///        permutations) cannot throw and are left bare.
#pragma once

#include <atomic>
#include <exception>

namespace saucepan::internal {

/// @brief The first exception thrown by the iterations of one parallel loop. Use:
/// @code
///   FirstError errors;
///   #pragma omp parallel for
///   for (long long i = 0; i < n; ++i) errors.guard([&] { ... });
///   errors.rethrow();
/// @endcode
/// Once one iteration has thrown, the iterations not yet started are skipped (each still runs guard, which returns
/// at once), so the loop ends soon; which error is kept when two threads throw at once is not determined.
class FirstError {
public:
    /// Run @a body, keeping what it throws instead of letting it leave the calling thread's structured block.
    template <typename Body> void guard(Body&& body) noexcept
    {
        if (mFailed.load(std::memory_order_relaxed)) return;
        try {
            body();
        } catch (...) {
            keep(std::current_exception());
        }
    }

    /// Whether an iteration has thrown.
    bool failed() const noexcept { return mFailed.load(std::memory_order_relaxed); }

    /// Rethrow the first exception kept, if any; call it after the parallel loop, on the thread that started it.
    void rethrow() const
    {
        if (mError) std::rethrow_exception(mError);
    }

private:
    void keep(std::exception_ptr e) noexcept
    {
        // a spin lock on an atomic flag: a std::mutex could throw std::system_error here, in a noexcept function
        while (mLock.test_and_set(std::memory_order_acquire)) {
        }
        if (!mError) mError = e;
        mFailed.store(true, std::memory_order_relaxed);
        mLock.clear(std::memory_order_release);
    }

    std::exception_ptr mError;
    std::atomic<bool> mFailed{false};
    std::atomic_flag mLock = ATOMIC_FLAG_INIT;
};

} // namespace saucepan::internal
