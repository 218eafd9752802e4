// The index of refraction against wavelength (core/dispersion.h): each
// named glass against its published indices, the Abbe form against its
// definition, and the curves a dielectric cannot use refused.
#include <gtest/gtest.h>

#include <cmath>

#include "core/dispersion.h"

namespace caustica {
namespace {

struct Published {
    const char* name;
    double n_d, V_d;
    double n_F, n_C;  // 0: not quoted
};

// n_d and V_d from the makers' data sheets (the Schott catalogue) and the
// papers the coefficients come from; n_F and n_C where the sheet quotes
// them to five decimals.
const Published kPublished[] = {
    {"N-BK7", 1.51680, 64.17, 1.52238, 1.51432},
    {"BAF10", 1.67003, 47.11, 0.0, 0.0},
    {"SF11", 1.78472, 25.76, 0.0, 0.0},
    {"F2", 1.62004, 36.37, 0.0, 0.0},
    {"fused silica", 1.45846, 67.82, 1.46313, 1.45637},
    {"LF5", 1.58144, 40.85, 0.0, 0.0},
    {"N-FK51A", 1.48656, 84.47, 0.0, 0.0},
    {"N-LASF9", 1.85025, 32.17, 0.0, 0.0},
    {"N-SF5", 1.67271, 32.25, 0.0, 0.0},
    {"N-SF10", 1.72828, 28.53, 0.0, 0.0},
};

TEST(Dispersion, NamedGlassesMatchTheirPublishedIndices) {
    for (const Published& p : kPublished) {
        const auto g = named_glass(p.name);
        ASSERT_TRUE(g.has_value()) << p.name;
        EXPECT_TRUE(g->dispersive()) << p.name;
        EXPECT_NEAR(g->ior(kLineD), p.n_d, 1e-4) << p.name;
        // V_d to 0.1 is n_F - n_C to about 2e-5 for these glasses.
        EXPECT_NEAR(g->abbe_number(), p.V_d, 0.1) << p.name;
        if (p.n_F > 0.0) {
            EXPECT_NEAR(g->ior(kLineF), p.n_F, 1e-4) << p.name;
            EXPECT_NEAR(g->ior(kLineC), p.n_C, 1e-4) << p.name;
        }
        EXPECT_EQ(g->problem(), "") << p.name;
    }
}

TEST(Dispersion, EveryCatalogueEntryIsAUsableNormalDispersion) {
    for (const std::string& name : glass_names()) {
        const auto g = named_glass(name);
        ASSERT_TRUE(g.has_value()) << name;
        EXPECT_EQ(g->problem(), "") << name;
        // Normal dispersion over the visible: the index falls with wavelength.
        for (double l = 360.0; l < 830.0; l += 10.0) EXPECT_GT(g->ior(l), g->ior(l + 10.0)) << name << " " << l;
        EXPECT_GT(g->abbe_number(), 10.0) << name;
        EXPECT_LT(g->abbe_number(), 100.0) << name;
    }
    // The gems' indices, to the precision their sources quote.
    EXPECT_NEAR(named_glass("diamond")->ior(kLineD), 2.417, 2e-3);
    EXPECT_NEAR(named_glass("sapphire")->ior(kLineD), 1.768, 1e-3);
    // Wood and Nassau's crystal (12 mol % yttria): 2.1588 at the d line.
    EXPECT_NEAR(named_glass("cubic zirconia")->ior(kLineD), 2.1588, 1e-3);
    EXPECT_NEAR(named_glass("water")->ior(kLineD), 1.3330, 1e-4);
}

TEST(Dispersion, NamesIgnoreCaseSpacesAndTheLeadFreePrefix) {
    for (const char* n : {"BK7", "bk7", "N-BK7", "n_bk7"}) {
        ASSERT_TRUE(named_glass(n).has_value()) << n;
        EXPECT_EQ(named_glass(n)->ior(500.0), named_glass("BK7")->ior(500.0)) << n;
    }
    EXPECT_TRUE(named_glass("Fused-Silica").has_value());
    EXPECT_FALSE(named_glass("unobtainium").has_value());
    EXPECT_FALSE(named_glass("N-SF11").has_value()) << "another glass than SF11";
    EXPECT_FALSE(named_glass("SF5").has_value()) << "another glass than N-SF5";
    for (const char* n : {"FK51A", "N-FK51A", "n fk51a"}) EXPECT_TRUE(named_glass(n).has_value()) << n;
    EXPECT_EQ(named_glass("LASF9")->ior(500.0), named_glass("N-LASF9")->ior(500.0));
    EXPECT_FALSE(named_glass("").has_value());
}

// glTF's KHR_materials_dispersion: n_d at the d line, (n_d - 1) / (n_F -
// n_C) = V_d, exactly; V_d = 0 is no dispersion.
TEST(Dispersion, TheAbbeFormHasItsIndexAndItsAbbeNumber) {
    for (const double V : {20.0, 40.0, 64.17, 90.0}) {
        const Dispersion d = Dispersion::abbe(1.6, V);
        EXPECT_NEAR(d.ior(kLineD), 1.6, 1e-12);
        EXPECT_NEAR(d.abbe_number(), V, 1e-9 * V);
        EXPECT_GT(d.ior(450.0), d.ior(650.0));
    }
    const Dispersion none = Dispersion::abbe(1.5, 0.0);
    EXPECT_FALSE(none.dispersive());
    EXPECT_EQ(none.ior(400.0), 1.5);
    EXPECT_EQ(none.abbe_number(), 0.0);
    EXPECT_EQ(Dispersion::constant(1.5).problem(), "");
}

TEST(Dispersion, UnusableCurvesAreNamed) {
    // A resonance inside the visible: C = 0.25 um^2 is a pole at 500 nm.
    EXPECT_NE(Dispersion::sellmeier({1.0, 0.0, 0.0, 0.0}, {0.25, 0.0, 0.0, 0.0}).problem().find("pole at 500.0 nm"),
              std::string::npos);
    EXPECT_NE(Dispersion::cauchy(0.5, 0.0).problem().find("not a finite index of 1 or more"), std::string::npos);
    EXPECT_NE(Dispersion::sellmeier({NAN, 0.0, 0.0, 0.0}, {0.01, 0.0, 0.0, 0.0}).problem().find("not finite"),
              std::string::npos);
    EXPECT_NE(Dispersion::constant(0.9).problem(), "");
}

}  // namespace
}  // namespace caustica
