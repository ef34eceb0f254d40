/* rayd serve (session/serve.c). */
#ifndef RD_SESSION_SERVE_H
#define RD_SESSION_SERVE_H

/* argv[0] = "serve". Returns the exit status. */
int rd_serve_main(int argc, char **argv);

#endif
