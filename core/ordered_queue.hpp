#pragma once
// Work items 0..n-1 computed on worker threads, at most `window` items ahead of the consumer,
// which takes the results in item order (the same results, in the same order, on any number of
// threads). What an item's work throws is rethrown to the consumer by take(). The destructor stops
// and joins the workers on every way out, exceptions included.

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

namespace bdisp {

template <class Result>
class OrderedQueue {
public:
    using Work = std::function<Result(std::size_t item)>;

    /// `make_worker` is called once on each of the min(n_threads, n_items) worker threads and gives
    /// that thread's work (its own state, such as a connection, opened lazily in it); it must not
    /// throw. n_threads >= 1 when n_items > 0.
    OrderedQueue(std::size_t n_items, std::size_t n_threads, std::size_t window, std::function<Work()> make_worker)
        : m_slots(n_items), m_window(std::max<std::size_t>(window, 1)) {
        const std::size_t n = std::min(n_threads, n_items);
        for (std::size_t t = 0; t < n; ++t) m_threads.emplace_back([this, make_worker] { run(make_worker()); });
    }
    ~OrderedQueue() {
        {
            std::lock_guard lock(m_mutex);
            m_stop = true;
        }
        m_window_moved.notify_all();
        m_threads.clear();  // joins
    }
    OrderedQueue(const OrderedQueue&) = delete;
    OrderedQueue& operator=(const OrderedQueue&) = delete;

    /// Whether take() would return at once (the next item's work is done).
    bool ready() {
        std::lock_guard lock(m_mutex);
        return m_next_to_take < m_slots.size() && m_slots[m_next_to_take].done;
    }
    /// Waits at most `timeout` for the next item's work; whether it is done.
    template <class Rep, class Period>
    bool wait_ready_for(std::chrono::duration<Rep, Period> timeout) {
        std::unique_lock lock(m_mutex);
        const std::size_t k = m_next_to_take;
        if (k >= m_slots.size()) return false;
        return m_slot_ready.wait_for(lock, timeout, [&] { return m_slots[k].done; });
    }

    /// The result of the next item, when its work is done; rethrows what that work threw.
    Result take() {
        Slot s;
        {
            std::unique_lock lock(m_mutex);
            const std::size_t k = m_next_to_take;
            m_slot_ready.wait(lock, [&] { return m_slots[k].done; });
            s = std::move(m_slots[k]);
            m_slots[k] = Slot{};  // a taken result does not wait in memory
            m_next_to_take = k + 1;
        }
        m_window_moved.notify_all();
        if (s.error) std::rethrow_exception(s.error);
        return std::move(*s.result);
    }

private:
    struct Slot {
        bool done = false;
        std::optional<Result> result;
        std::exception_ptr error;
    };
    void run(const Work& work) {
        for (;;) {
            std::size_t k = 0;
            {
                std::unique_lock lock(m_mutex);
                m_window_moved.wait(lock, [&] { return m_stop || m_next_to_claim < m_next_to_take + m_window; });
                if (m_stop || m_next_to_claim >= m_slots.size()) return;
                k = m_next_to_claim++;
            }
            Slot s;
            try {
                s.result.emplace(work(k));
            } catch (...) {
                s.error = std::current_exception();
            }
            s.done = true;
            {
                std::lock_guard lock(m_mutex);
                m_slots[k] = std::move(s);
            }
            m_slot_ready.notify_all();
        }
    }

    std::vector<Slot> m_slots;
    const std::size_t m_window;  // finished results wait in memory for their turn; this bounds how many
    std::mutex m_mutex;
    std::condition_variable m_slot_ready;    // a worker finished a slot
    std::condition_variable m_window_moved;  // the consumer took a slot, or the queue stops
    std::size_t m_next_to_claim = 0, m_next_to_take = 0;
    bool m_stop = false;
    std::vector<std::jthread> m_threads;  // last: joined before the slots go
};

}  // namespace bdisp
