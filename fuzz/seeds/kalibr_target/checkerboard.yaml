target_type: 'checkerboard' #gridtype
targetCols: 9               #number of internal chessboard corners
targetRows: 6               #number of internal chessboard corners
rowSpacingMeters: 0.025     #size of one chessboard square [m]
colSpacingMeters: 0.025     #size of one chessboard square [m]
