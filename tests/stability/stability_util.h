// What the stability cases (docs/stability.md) share: their scenes in
// scenes/tests/, the stored flux with its standard error, and checks of a
// rendered film.
//
// Tolerances come from the estimators' own noise: the per-photon-path
// standard error of a stored flux (as in test_shooting_pass.cpp), the known
// variance of a k-nearest-neighbour estimate (mapping/photon_map.h), or the
// spread over independent seeds, plus a stated bias bound. Every test prints
// the numbers it measured.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/scene.h"
#include "passes/film.h"
#include "passes/pass_config.h"
#include "passes/shooting_pass.h"

namespace caustica::stability {

constexpr double kSigmas = 4.5;  // bound on |estimate - truth| in standard errors

inline double sq(double x) { return x * x; }

// ------------------------------------------------------------ scene files

std::string test_scene_path(const std::string& file);

// scenes/tests/<name>.toml, with each `from` text (which must occur exactly
// once) replaced by `to`.
Scene load_test_scene(const std::string& name,
                      const std::vector<std::pair<std::string, std::string>>& replace = {});

// The default pass configuration under `overrides` ("key=value").
PassConfig pass_config(const std::vector<std::string>& overrides);

// ------------------------------------------------------------ measurement

struct Flux {
    double phi = 0.0;  // W (luminance)
    double se = 0.0;   // standard error
};

// Stored flux on one surface (every surface for -1) with its standard error:
// path i contributes X_i = N Phi_i (0 if it stored nothing on it), the flux
// is mean(X), and its standard error sqrt((N sum Phi_i^2 - Phi^2) / (N - 1))
// (independent paths; the Sobol' streams are at least as good).
Flux stored_flux(const PhotonList& list, int surface = -1);

// Lines of `text` that contain `what`.
int count_lines(const std::string& text, const std::string& what);

// Every pixel of every layer of a film is finite.
bool film_is_finite(const Film& film);

}  // namespace caustica::stability
