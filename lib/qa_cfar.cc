#include <boost/test/unit_test.hpp>
BOOST_AUTO_TEST_CASE(placeholder_replaced_by_kernel_tests) { BOOST_CHECK(true); }
