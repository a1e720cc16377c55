#include "sim/scene/crs.h"

#include <gtest/gtest.h>

#include "sim/core/units.h"

namespace photongate::sim {
namespace {

int epsg(double lat_deg, double lon_deg) {
    return utm_epsg_for(lat_deg * kDegToRad, lon_deg * kDegToRad);
}

TEST(ProductsCrs, UtmZoneOfTheOrigin) {
    EXPECT_EQ(epsg(43.0, -81.0), 32617);
    EXPECT_EQ(epsg(-33.9, 18.4), 32734);
    EXPECT_EQ(epsg(0.0, 179.9), 32660);
    EXPECT_EQ(epsg(0.0, -180.0), 32601);
}

TEST(ProductsCrs, NorwayAndSvalbardExceptions) {
    EXPECT_EQ(epsg(60.0, 5.0), 32632);  // Bergen: 32V widened (plain rule: 31)
    EXPECT_EQ(epsg(60.0, 2.0), 32631);
    EXPECT_EQ(epsg(78.0, 8.0), 32631);   // Svalbard
    EXPECT_EQ(epsg(78.0, 15.6), 32633);  // Longyearbyen (plain rule: 33 too)
    EXPECT_EQ(epsg(78.0, 20.0), 32633);  // plain rule: 34, which Svalbard does not use
    EXPECT_EQ(epsg(78.0, 30.0), 32635);
}

TEST(ProductsCrs, UpsBeyondUtm) {
    EXPECT_EQ(epsg(84.0, 10.0), 32633);
    EXPECT_EQ(epsg(84.5, 10.0), 5041);
    EXPECT_EQ(epsg(-80.0, 0.0), 32731);
    EXPECT_EQ(epsg(-80.5, 0.0), 5042);
}

}  // namespace
}  // namespace photongate::sim
