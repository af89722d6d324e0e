/* config.c - the INI reader (config.h). */
#include "config.h"

#include <ctype.h>
#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#define CONFIG_MAX_SECTION 64

static char *trim(char *s)
{
	char *e;

	while (isspace((unsigned char)*s))
		s++;
	e = s + strlen(s);
	while (e > s && isspace((unsigned char)e[-1]))
		*--e = '\0';
	return s;
}

/* Cut a comment: from a '#' or ';' at the start or after white space. */
static void strip_comment(char *s)
{
	for (char *p = s; *p; p++)
		if ((*p == '#' || *p == ';') && (p == s || isspace((unsigned char)p[-1]))) {
			*p = '\0';
			return;
		}
}

/* One line without its newline: 0, 1 at end of file, -EMSGSIZE for a line too long, or -errno. */
static int read_line(FILE *f, char *buf, size_t n)
{
	size_t len;

	errno = 0;
	if (!fgets(buf, (int)n, f))
		return ferror(f) ? -(errno ? errno : EIO) : 1; /* e.g. EISDIR */
	len = strlen(buf);
	if (len && buf[len - 1] == '\n') {
		buf[len - 1] = '\0';
		return 0;
	}
	if (len == n - 1 && !feof(f))
		return -EMSGSIZE;
	return 0; /* last line without a newline */
}

static bool valid_name(const char *s)
{
	if (!*s)
		return false;
	for (; *s; s++)
		if (!isalnum((unsigned char)*s) && *s != '_' && *s != '-' && *s != '.')
			return false;
	return true;
}

static int parse_line(char *raw, char *section, config_entry_fn fn, void *ctx, unsigned int line,
		      char *why, size_t n)
{
	char *s, *eq, *key, *value;

	s = trim(raw);
	if (!*s || *s == '#' || *s == ';')
		return 0;
	strip_comment(s);
	s = trim(s);
	if (*s == '[') {
		size_t len = strlen(s);

		if (s[len - 1] != ']') {
			snprintf(why, n, "section header '%s' lacks its closing ']'", s);
			return -EINVAL;
		}
		s[len - 1] = '\0';
		s = trim(s + 1);
		if (!valid_name(s) || strlen(s) >= CONFIG_MAX_SECTION) {
			snprintf(why, n, "invalid section name '[%s]' (letters, digits, '_', '-')", s);
			return -EINVAL;
		}
		strcpy(section, s);
		return fn(ctx, section, NULL, NULL, line, why, n);
	}
	eq = strchr(s, '=');
	if (!eq) {
		snprintf(why, n, "expected 'key = value' or '[section]', got '%s' (missing '=')", s);
		return -EINVAL;
	}
	*eq = '\0';
	key = trim(s);
	value = trim(eq + 1);
	if (!valid_name(key)) {
		snprintf(why, n, "invalid key '%s' before '='", key);
		return -EINVAL;
	}
	return fn(ctx, *section ? section : NULL, key, value, line, why, n);
}

int config_read(const char *path, config_entry_fn fn, void *ctx, char *err, size_t n)
{
	char buf[CONFIG_MAX_LINE], why[512], section[CONFIG_MAX_SECTION] = "";
	unsigned int line = 0;
	FILE *f;
	int r = 0;

	f = fopen(path, "re");
	if (!f) {
		r = -errno;
		snprintf(err, n, "cannot read config file %s: %s", path, strerror(-r));
		return r;
	}
	while (r == 0) {
		line++;
		why[0] = '\0';
		r = read_line(f, buf, sizeof(buf));
		if (r == 1) {
			r = 0;
			break;
		}
		if (r == -EMSGSIZE) {
			snprintf(err, n, "%s:%u: line too long (at most %d characters)", path, line,
				 CONFIG_MAX_LINE - 2);
			r = -EINVAL;
		} else if (r < 0) {
			snprintf(err, n, "cannot read config file %s: %s", path, strerror(-r));
		} else {
			r = parse_line(buf, section, fn, ctx, line, why, sizeof(why));
			if (r < 0)
				snprintf(err, n, "%s:%u: %s", path, line, why);
		}
	}
	fclose(f);
	return r;
}
