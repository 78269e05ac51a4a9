#pragma once
//! The tangential springs between particles of a law with per-pair history (Hertz-Mindlin's
//! Mindlin spring): one 3-vector per Verlet pair slot, aligned with the list's partners.
//!
//! The springs live with the list they were written for (its offsets and partners are kept
//! here): at a list rebuild they are carried over to the new list by a merge walk of each row's
//! sorted partners, at a spatial sort the pairs are renumbered through the permutation and
//! re-sorted. Both run at rebuilds only, on one thread, into scratch kept between rebuilds; the
//! step loop reads and writes the springs of its contacts in place (a worker only those of its
//! own rows, so the threads never share one). A law without history never calls any of this.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/shared_array.h"

namespace tumbler {

class PairHistory {
  public:
    //! (pairs, 3) accumulated tangential displacements [m] of the list last carried over to,
    //! of particle i relative to its partner j > i.
    double* springs() { return spring_.data(); }
    const double* springs() const { return spring_.data(); }
    std::size_t pairs() const { return partners_.size(); }
    //! No history (the selected law keeps none).
    void clear();
    //! At a list rebuild, onto the new list (offsets: n + 1, partners sorted in each row): a
    //! pair in both lists keeps its spring, a new pair starts at zero.
    void carry_over(const std::int32_t* offsets, const std::int32_t* partners, std::size_t n);
    //! At a spatial sort, before the list rebuild: particle row k becomes old row order[k].
    void permute(const std::vector<std::int32_t>& order);
    //! The springs that are not +0 (a spring at rest or of a pair not touching is +0), as pairs
    //! i < j and (m, 3) springs: what a checkpoint stores.
    void nonzero(std::vector<std::int32_t>& i, std::vector<std::int32_t>& j,
                 std::vector<double>& spring) const;
    //! Replace the history by m pairs (i, j) with springs (m, 3), in any order, i != j (i > j:
    //! the spring is of j relative to i and is stored negated), for n particles. They map onto
    //! the list at the next carry_over.
    void assign(std::size_t n, std::size_t m, const std::int32_t* i, const std::int32_t* j,
                const double* spring);

  private:
    //! The list of pairs in rows_ (row of each pair, any order) with springs into offsets_,
    //! partners_, spring_: counting sort by row, then each row sorted by partner.
    void sort_pairs(std::size_t n);

    AlignedVector<std::int32_t> offsets_, partners_;  // the list the springs belong to
    AlignedVector<double> spring_;
    // Scratch, kept so that warm rebuilds do not allocate.
    AlignedVector<std::int32_t> rows_, other_, inverse_;
    AlignedVector<double> scratch_;
};

}  // namespace tumbler
