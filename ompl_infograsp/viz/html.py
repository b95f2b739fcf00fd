def render_html(result, path):
    raise NotImplementedError
