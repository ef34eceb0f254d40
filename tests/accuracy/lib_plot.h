/* A small log-log plot rasteriser for accuracy_report: lines with point
 * marks over decade grids, tick labels in a 3x5 pixel font, numbered
 * legend swatches (the names go in the Markdown caption). */
#ifndef RD_TEST_ACC_PLOT_H
#define RD_TEST_ACC_PLOT_H

struct ra_plot_series {
	const double *x, *y;
	int n;
};

/* Writes a w x h RGBA8 PNG of the series on log10 axes (decades chosen to
 * cover every positive point; hline > 0 draws dashed horizontal lines at
 * hline and hline2). Returns 0, or -1 (printed). */
int ra_plot_loglog(const char *path, int w, int h, const struct ra_plot_series *s, int ns,
		   double hline, double hline2);

#endif
