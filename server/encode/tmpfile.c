/* Temporary files beside an output, renamed into place when complete, so
 * readers never see half an image. encode/ */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "core/mem.h"
#include "encode_int.h"

/* Opens "<path>.tmp-<pid>-<n>" exclusively in the target's directory, so the
 * rename is atomic and concurrent writers never share a temporary. */
int rd_encode__open_temp(const char *path, char **tmp_out)
{
	static unsigned long seq;
	size_t len = strlen(path) + 48;
	char *tmp = rd_malloc(len);
	int fd = -1;

	if (!tmp) {
		errno = ENOMEM;
		return -1;
	}
	for (int tries = 0; tries < 100; tries++) {
		unsigned long n = __atomic_fetch_add(&seq, 1, __ATOMIC_RELAXED);
		snprintf(tmp, len, "%s.tmp-%ld-%lu", path, (long)getpid(), n);
		fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
		if (fd >= 0 || errno != EEXIST)
			break;
	}
	if (fd < 0) {
		int e = errno;
		rd_free(tmp);
		errno = e;
		return -1;
	}
	*tmp_out = tmp;
	return fd;
}
