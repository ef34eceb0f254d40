/* encode/ internals shared by the file writers. */
#ifndef RD_ENCODE_INT_H
#define RD_ENCODE_INT_H

/* Opens "<path>.tmp-<pid>-<n>" exclusively in the target's directory and
 * returns the descriptor (the name, rd_free it, in *tmp_out), or -1 with
 * errno set. */
int rd_encode__open_temp(const char *path, char **tmp_out);

#endif
