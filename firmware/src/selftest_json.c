/* selftest_json.c - the --self-test report as JSON (selftest_json.h). */
#include "selftest_json.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>

#ifndef IMULOG_VERSION
#define IMULOG_VERSION "unknown"
#endif

/* s as a JSON string, or null. */
static void json_str(FILE *f, const char *s)
{
	if (!s) {
		fputs("null", f);
		return;
	}
	fputc('"', f);
	for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
		if (*p == '"' || *p == '\\')
			fprintf(f, "\\%c", *p);
		else if (*p < 0x20 || *p == 0x7F)
			fprintf(f, "\\u%04x", *p);
		else
			fputc(*p, f);
	}
	fputc('"', f);
}

/* v, or null when not known (or not finite). */
static void json_num(FILE *f, bool known, double v)
{
	if (known && isfinite(v))
		fprintf(f, "%.9g", v);
	else
		fputs("null", f);
}

static bool measured(const struct selftest_chip *ch)
{
	return ch->status == SELFTEST_PASSED || ch->status == SELFTEST_FAILED;
}

static void print_axes(FILE *f, const struct selftest_chip *ch)
{
	bool m = measured(ch);

	fputs("      \"axes\": [", f);
	for (int a = 0; a < 3; a++) {
		fprintf(f, "%s\n        {\"axis\": \"%c\", \"off\": ", a ? "," : "", "xyz"[a]);
		json_num(f, m, ch->res.off[a]);
		fputs(", \"on\": ", f);
		json_num(f, m, ch->res.on[a]);
		fputs(", \"deflection\": ", f);
		json_num(f, m, ch->res.deflection[a]);
		fputs(", \"lo\": ", f);
		json_num(f, true, ch->spec.lo[a]);
		fputs(", \"hi\": ", f);
		json_num(f, true, ch->spec.hi[a]);
		fprintf(f, ", \"pass\": %s}", m ? (ch->res.pass[a] ? "true" : "false") : "null");
	}
	fputs("\n      ]\n", f);
}

static void print_chip(FILE *f, const struct selftest_chip *ch)
{
	fputs("    {\"sensor\": ", f);
	json_str(f, ch->sensor);
	fputs(", \"part\": ", f);
	json_str(f, ch->spec.chip);
	fprintf(f, ", \"address\": %u, \"status\": \"%s\",\n", ch->spec.addr,
		selftest_status_name(ch->status));
	fprintf(f, "      \"who_am_i\": {\"register\": %u, \"read\": ", ch->spec.id_reg);
	if (ch->id_read)
		fprintf(f, "%u", ch->id);
	else
		fputs("null", f);
	fprintf(f, ", \"expected\": %u},\n      \"error\": ", ch->spec.id_expected);
	json_str(f, ch->error[0] ? ch->error : NULL);
	fputs(", \"unit\": ", f);
	json_str(f, ch->spec.unit);
	fprintf(f, ", \"range\": %u,\n", ch->spec.range);
	print_axes(f, ch);
	fputs("    }", f);
}

int selftest_json_print(FILE *f, const char *bus, const char *bus_error,
			const struct selftest_chip *chips, size_t n)
{
	bool pass = !bus_error && n > 0;

	for (size_t i = 0; i < n; i++)
		pass &= chips[i].status == SELFTEST_PASSED;
	fprintf(f, "{\n  \"format\": \"imulogd-self-test\", \"version\": %d, \"imulogd\": ",
		SELFTEST_JSON_VERSION);
	json_str(f, IMULOG_VERSION);
	fputs(",\n  \"bus\": ", f);
	json_str(f, bus);
	fputs(", \"bus_error\": ", f);
	json_str(f, bus_error);
	fprintf(f, ", \"pass\": %s,\n  \"chips\": [", pass ? "true" : "false");
	for (size_t i = 0; i < n; i++) {
		fputs(i ? ",\n" : "\n", f);
		print_chip(f, &chips[i]);
	}
	fputs(n ? "\n  ]\n}\n" : "]\n}\n", f);
	return fflush(f) == 0 && !ferror(f) ? 0 : -EIO;
}
