/* assert_near.h - cmocka assertion for floating-point values: |a - b| <= eps, printing both
 * values (17 significant digits) on failure. Include after <cmocka.h>. */
#ifndef IMULOG_TEST_ASSERT_NEAR_H
#define IMULOG_TEST_ASSERT_NEAR_H

#include <math.h>

#define assert_near(a, b, eps) near_((double)(a), (double)(b), (double)(eps), __FILE__, __LINE__)

static inline void near_(double a, double b, double eps, const char *file, int line)
{
	if (!(fabs(a - b) <= eps)) {
		print_error("%.17g != %.17g (eps %.3g)\n", a, b, eps);
		_fail(file, line);
	}
}

#endif
