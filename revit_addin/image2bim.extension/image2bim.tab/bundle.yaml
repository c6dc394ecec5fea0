title: image2bim
