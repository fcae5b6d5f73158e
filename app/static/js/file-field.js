/* A file picker that reads a small text file into a form's text area (the platform takes no
   uploads: the text is posted like any other field). */
"use strict";
document.querySelectorAll("input[type=file][data-fills]").forEach(function (picker) {
  picker.addEventListener("change", function () {
    const file = picker.files && picker.files[0];
    if (!file) {
      return;
    }
    file.text().then(function (text) {
      document.getElementById(picker.dataset.fills).value = text;
      const name = document.getElementById(picker.dataset.names);
      if (name) {
        name.value = file.name;
      }
    });
  });
});
