/* `rayd color`: the colour pipeline's display transforms as a calculator on
 * stdin/stdout. session/ — called by main.c. */
#ifndef RD_SESSION_COLORCMD_H
#define RD_SESSION_COLORCMD_H

/* Runs `rayd color` with argv[0] = "color" and its options after it.
 * Reads lines from stdin and writes one result line per input line to
 * stdout (flushed whenever stdin has nothing more ready, so it can be
 * driven line by line). Returns the exit status: 0 done, 2 bad usage or a
 * bad input line (one "rayd: ..." line on stderr; the lines before it are
 * already answered), 1 when stdout cannot be written. Single-threaded;
 * keeps no state between calls. */
int rd_colorcmd_main(int argc, char **argv);

#endif
