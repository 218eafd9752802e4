// Building scene tables in code (the pbrt-v4 and glTF importers, the
// loader's [[import]]): the number lists and the transform matrix as
// scene.toml writes them.
#pragma once

#include <vector>

#include <toml++/toml.h>

#include "core/math.h"

namespace caustica {

inline toml::array number_array(const std::vector<double>& v) {
    toml::array a;
    for (double x : v) a.push_back(x);
    return a;
}

inline toml::array vec3_array(const DVec3& v) { return toml::array{v.x, v.y, v.z}; }

// `transform = { matrix = [...] }`: row by row, the last row [0, 0, 0, 1].
inline toml::table matrix_table(const glm::dmat4& m) {
    std::vector<double> v(16);
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) v[4 * r + c] = m[c][r];
    }
    v[12] = v[13] = v[14] = 0.0;
    v[15] = 1.0;
    toml::table t;
    t.insert_or_assign("matrix", number_array(v));
    return t;
}

// The matrix of a table's `transform.matrix` (identity without one).
inline glm::dmat4 table_matrix(const toml::table& t) {
    glm::dmat4 m(1.0);
    if (const auto* a = t["transform"]["matrix"].as_array(); a && a->size() == 16) {
        for (int r = 0; r < 4; ++r) {
            for (int c = 0; c < 4; ++c) m[c][r] = (*a)[size_t(4 * r + c)].value_or(0.0);
        }
    }
    return m;
}

}  // namespace caustica
