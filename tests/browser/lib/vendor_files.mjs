// What web_static/vendor/ holds: each vendored file, the npm package it comes from and its path
// inside that package. Shared by tools/vendor.mjs (writes) and vendor_checksums.test.mjs (checks).
export const VENDORED = [
  {
    package: 'uplot',
    dir: 'uplot',
    files: [
      ['dist/uPlot.esm.js', 'uPlot.esm.js'],
      ['dist/uPlot.min.css', 'uPlot.min.css'],
      ['LICENSE', 'LICENSE'],
    ],
  },
  {
    package: 'three',
    dir: 'three',
    files: [
      ['build/three.module.min.js', 'three.module.min.js'],
      ['examples/jsm/controls/OrbitControls.js', 'OrbitControls.js'],
      ['LICENSE', 'LICENSE'],
    ],
  },
];
